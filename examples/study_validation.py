"""Study: does Motion-Sphere validation tell valid from invalid on the paper's 52 sensed unit motions?

For every OpenIA unit motion (``../shared/data/openia-unit-motions``, 10 Xsens MTw IMUs, five
folders = five sessions) and the CMU optical takes (``bvh-cmu``, ``asfamc-cmu``):

1. the hinge calibration found per session (each folder's pooled fit: turn and tilt of each
   elbow's and knee's plane, the soft-tissue coefficients) and per file (its own fit, and how far
   it is from its session's — a file that stands out);
2. the verdict per file and bone of the default pipeline ``validate(to_humanoid(load(path)))``
   (session calibration, the body's anatomical ranges, IMU tolerance 5°, min run 3), with the
   bone, frames and degrees of every violation;
3. the same files judged the old way (each clip calibrated to its own frame 0 only, the editing
   model's limits, 2°, min run 1) and the authors' way (their ±4°, 0-132° forearm/shank lunes);
4. Motion-Sphere pictures of the worst files and of the paper's Fig. 7 and Fig. 9 (a) cases;
5. the CMU hands' neutral: the bend of each hand while its arm hangs, the flagged hand frames with
   the variants of the neutral measured for issue #12's last point (twist only, the default; the
   full neutral; from relaxed frames; the swing bounded; the swing beyond a resting bend), and the
   wrist read in the rig's own frames, with no calibration (the BVH's hand frame, its thumb radial).

Writes to OUT (default ``study-validation/``): ``tables.md`` (the tables of
``docs/study_validation.md``), ``results.json`` and the PNG pictures.

    python examples/study_validation.py [-o OUT] [--no-pictures]
"""

from __future__ import annotations

import argparse
import json
import warnings
from pathlib import Path

import numpy as np

import motionsphere as ms
from motionsphere.kinematics.calibration import DISAGREE_DEG, LIMBS, session_calibration

DATA = Path(__file__).resolve().parents[2] / "shared" / "data"
SENSED = DATA / "openia-unit-motions"
MOCAP = sorted((DATA / "bvh-cmu").glob("*.bvh")) + [DATA / "asfamc-cmu" / "01_01.amc"]
ROT = ("sphere", "twist")
#: The paper's figures this study compares with: Fig. 7 (sensed and edited right arm and leg of a
#: hook inside the KCA) and Fig. 9 (a) (a sensed right lower leg in the KUA, an acquisition error).
FIGURES = {"fig7_right_arm": ("right-arm/RHS_UM05.txt", "right_arm"),
           "fig9a_right_leg": ("right-foot/RF_UM12.txt", "right_leg")}  # fmt: skip


def flagged(report: ms.ValidationReport) -> dict[str, dict]:
    """Per violating bone: frames, runs, largest angle [deg]."""
    out = {}
    for b in report.violations:
        r = report.bones[b]
        frames = np.union1d(r.frames, r.twist_frames)
        out[b] = {
            "frames": int(frames.size),
            "runs": [list(x) for x in (r.runs or r.twist_runs)],
            "max_deg": round(max(r.max_excursion_deg, r.max_twist_excess_deg), 1),
            "twist": bool(r.twist_frames.size),
        }
    return out


def share(report: ms.ValidationReport) -> tuple[int, int]:
    """(flagged bone-frames, all bone-frames) of the sphere and twist checks."""
    n = sum(int(np.union1d(r.frames, r.twist_frames).size) for r in report.bones.values())
    return n, report.num_frames * len(report.bones)


def sensed_study() -> dict:
    sessions, files = {}, {}
    for folder in sorted(p for p in SENSED.iterdir() if p.is_dir()):
        cal = session_calibration(folder, fmt="openia")
        sessions[folder.name] = {
            "recordings": len(cal.files),
            "limbs": {
                limb: {
                    "turn_deg": cal.turns_deg.get(limb),
                    **(cal.fits[limb].to_dict() if limb in cal.fits else {}),
                    "soft_tissue": cal.soft_tissue.get(limb),
                }
                for limb in LIMBS
            },  # fmt: skip
            "outliers": [[n, limb, round(d, 1)] for n, limb, d in cal.outliers()],
        }
        for path in sorted(folder.glob("*.txt")):
            src = ms.load(path)
            now = ms.validate(ms.to_humanoid(src), checks=ROT)
            raw = ms.to_humanoid(src, calibration="none")
            old = ms.validate(raw, checks=ROT, mode="limits", tolerance_deg=2.0, min_run=1)
            legacy = ms.validate(raw, checks=("sphere",), mode="legacy", tolerance_deg=2.0, min_run=1)
            own = {limb: round(f.turn_deg - cal.turns_deg[limb], 1)
                   for limb, f in cal.files[path.stem].items() if limb in cal.turns_deg}  # fmt: skip
            files[f"{folder.name}/{path.stem}"] = {
                "frames": now.num_frames,
                "ok": now.ok,
                "violations": flagged(now),
                "unmodelled": {b: round(u.max_deg, 1) for b, u in now.unmodelled.items()},
                "share": share(now),
                "own_minus_session_deg": own,
                "old": {"ok": old.ok, "share": share(old), "bones": sorted(old.violations)},
                "legacy": {"ok": legacy.ok, "share": share(legacy), "bones": sorted(legacy.violations)},
            }
    return {"sessions": sessions, "files": files}


def mocap_study() -> dict:
    out = {}
    for path in MOCAP:
        src = ms.load(path)
        m = ms.to_humanoid(src)
        now = ms.validate(m)
        old = ms.validate(ms.to_humanoid(src, calibration="none"), checks=ROT, mode="limits",
                          tolerance_deg=2.0, min_run=1)  # fmt: skip
        meta = m.metadata["hinge_calibration"]
        out[path.name] = {
            "frames": now.num_frames,
            "ok": now.ok,
            "violations": flagged(now),
            "failed_checks": now.failed_checks,
            "share": share(now),
            "old_share": share(old),
            "turns_deg": {k: round(v.get("turn_deg", 0.0), 1) for k, v in meta["limbs"].items()},
            "neutral_deg": {k: round(v, 1) for k, v in meta.get("neutral_deg", {}).items()},
            "floor_m": meta.get("floor_m"),
            "moved_m": meta.get("moved_m"),
        }
    return out


#: The hands' neutral variants: name -> (frames, what of the hanging mean's swing is taken off).
#: ``frames``: "hanging" (:func:`~motionsphere.kinematics.standing.hanging_mask`, the default) or
#: "relaxed" (:func:`relaxed_mask`); the swing part: "none" (the default: the twist only), "all",
#: ("at most", deg) or ("beyond", deg) a resting bend.
HAND_VARIANTS = {
    "its twist (the default)": ("hanging", "none"),
    "twist and swing (the full neutral)": ("hanging", "all"),
    "the full neutral, relaxed frames": ("relaxed", "all"),
    "twist + at most 15° of the swing": ("hanging", ("at most", 15.0)),
    "twist + at most 20° of the swing": ("hanging", ("at most", 20.0)),
    "twist + the swing beyond 15°": ("hanging", ("beyond", 15.0)),
    "twist + the swing beyond 20°": ("hanging", ("beyond", 20.0)),
    "relaxed frames, at most 15°": ("relaxed", ("at most", 15.0)),
}
HANDS = {"r_hand": ("RightElbow", "RightWrist", 1.0), "l_hand": ("LeftElbow", "LeftWrist", -1.0)}


def relaxed_mask(motion: ms.Motion, model: ms.Humanoid, hand: str) -> np.ndarray:
    """Frames (F,) of a relaxed hanging arm: the upper arm within 20° of down, the forearm within 40°
    of the upper arm (CMU 131's elbows read 30–35° at rest), the hand turning at most 60 °/s, 0.2 s."""
    from motionsphere.kinematics.calibration_value import HANGING_ARMS
    from motionsphere.kinematics.surface import runs_of
    from motionsphere.rotations import quat_apply, quat_conjugate, quat_multiply

    sk, n = model.skeleton, motion.num_frames
    g = np.asarray(motion.global_rotations)
    upper, fore = (quat_apply(g[:, sk.index(s)], np.broadcast_to(model.joint(s).bone_axis, (n, 3)))
                   for s in HANGING_ARMS[hand])  # fmt: skip
    loc = np.asarray(motion.local_rotations)[:, sk.index(hand)]
    turn = 2 * np.arccos(np.clip(np.abs(quat_multiply(quat_conjugate(loc[:-1]), loc[1:])[:, 0]), 0, 1))
    bend = np.sum(upper * fore, axis=1)
    ok = (-upper[:, 2] >= np.cos(np.radians(20.0))) & (bend >= np.cos(np.radians(40.0)))
    ok &= np.degrees(np.r_[0.0, turn]) * motion.fps <= 60.0
    return runs_of(ok, max(3, int(np.ceil(0.2 * motion.fps))))[0]


def _hand_neutral(mean: np.ndarray, axis: np.ndarray, part) -> np.ndarray:
    """The hand's neutral from its hanging mean rotation: its twist and the part of its swing taken off."""
    from motionsphere.rotations import quat_from_axis_angle, quat_multiply, swing_twist

    swing, twist = swing_twist(mean, axis)
    if part == "all":
        return mean
    angle = float(np.degrees(2 * np.arccos(min(1.0, abs(float(swing[0]))))))
    if part == "none" or angle == 0.0:
        return twist
    keep = min(angle, part[1]) if part[0] == "at most" else max(0.0, angle - part[1])
    v = swing[1:] * np.sign(swing[0] or 1.0)
    return quat_multiply(quat_from_axis_angle(v / np.linalg.norm(v), np.radians(keep)), twist)


def rig_wrist_deg(src: ms.Motion, hand: str) -> np.ndarray:
    """(F, 2) the wrist's flexion and radial deviation [deg] in the CMU BVH's own frames (rest: arms
    hanging along -y, thumb end sites toward +z, palms toward the body): the forearm's direction
    seen from the hand, no calibration."""
    from motionsphere.rotations import quat_apply, quat_conjugate

    elbow, wrist, palm = HANDS[hand]
    sk, g = src.skeleton, np.asarray(src.global_rotations)
    fore = quat_apply(g[:, sk.index(elbow)], np.broadcast_to([0.0, -1.0, 0.0], (src.num_frames, 3)))
    d = quat_apply(quat_conjugate(g[:, sk.index(wrist)]), fore)
    return np.degrees(np.stack([np.arctan2(-palm * d[:, 0], -d[:, 1]), np.arctan2(-d[:, 2], -d[:, 1])], 1))


def _flagged_frames(report: ms.ValidationReport, bone: str) -> np.ndarray:
    return np.union1d(report.bones[bone].frames, report.bones[bone].twist_frames)


def hand_study() -> dict:
    """Per CMU take: the hanging hands' bend [deg], the flagged hand frames per neutral variant, and
    (subject 131's BVHs, whose wrist holds the whole rotation) the wrist read in the rig's frames."""
    from dataclasses import replace

    from motionsphere.humanoid import humanoid_of
    from motionsphere.kinematics.calibration import Calibration, calibrate_members
    from motionsphere.kinematics.limb_turns import locals_from_globals, turn_limbs
    from motionsphere.kinematics.standing import hanging_mask
    from motionsphere.rotations import swing_twist

    out = {}
    for path in MOCAP:
        src = ms.load(path)
        raw = ms.to_humanoid(src, calibration="none")
        model = humanoid_of(raw)
        own = calibrate_members([(str(path), raw, model, False)])
        g = np.array(raw.global_rotations)
        turn_limbs(g, raw, model, Calibration(turns_deg=own.turns_deg))
        local = locals_from_globals(g, model.skeleton)
        take: dict = {"bend_deg": {}, "variants": {}}
        means = {}
        for frames in ("hanging", "relaxed"):
            for hand in HANDS:
                use = (hanging_mask if frames == "hanging" else relaxed_mask)(raw, model, hand)
                if use.any():
                    q = local[use, model.skeleton.index(hand)]
                    q = q * np.where(q @ q[0] < 0, -1.0, 1.0)[:, None]
                    means[frames, hand] = q.mean(axis=0) / np.linalg.norm(q.mean(axis=0))
        for hand in HANDS:
            if ("hanging", hand) in means:
                axis = np.asarray(model.joint(hand).bone_axis, dtype=np.float64)
                sw = swing_twist(means["hanging", hand], axis)[0]
                take["bend_deg"][hand] = round(float(np.degrees(2 * np.arccos(min(1.0, abs(sw[0]))))), 1)
        for name, (frames, part) in HAND_VARIANTS.items():
            neutral = dict(own.neutral)
            for hand in HANDS:
                if (frames, hand) in means:
                    axis = np.asarray(model.joint(hand).bone_axis, dtype=np.float64)
                    neutral[hand] = tuple(_hand_neutral(means[frames, hand], axis, part))
            rep = ms.validate(ms.to_humanoid(src, calibration=replace(own, neutral=neutral)))
            take["variants"][name] = {"hands": {h: _flagged_frames(rep, h).size for h in HANDS},
                                      "share": share(rep), "ok": rep.ok}  # fmt: skip
        if all(j in src.skeleton.names for h in HANDS for j in HANDS[h][:2]):
            rep = ms.validate(ms.to_humanoid(src), checks=ROT)
            rig = {}
            for hand in HANDS:
                w = rig_wrist_deg(src, hand)
                hang = hanging_mask(raw, model, hand)
                bad = _flagged_frames(rep, hand)
                rig[hand] = {
                    "hanging_median": np.median(w[hang], axis=0).round(1).tolist() if hang.any() else None,
                    "flagged_radial_median_max": (
                        [round(float(np.median(w[bad, 1])), 1), round(float(w[bad, 1].max()), 1)]
                        if bad.size else None
                    ),
                }  # fmt: skip
            take["rig_wrist_deg"] = rig
        out[path.name] = take
    return out


def hand_table(hands: dict) -> str:
    takes = [n for n, t in hands.items() if any(t["bend_deg"].values())]
    lines = ["## CMU hands' neutral: variants", "",
             "Hanging bend [deg]: " + "; ".join(f"{n} r {hands[n]['bend_deg'].get('r_hand')}, l "
                                               f"{hands[n]['bend_deg'].get('l_hand')}" for n in hands), "",
             _row("hands' neutral", *(f"{n} r_hand / l_hand" for n in takes), "CMU flagged"),
             _row(*["---"] * (len(takes) + 2))]  # fmt: skip
    for name in HAND_VARIANTS:
        counts = [hands[n]["variants"][name]["hands"] for n in takes]
        overall = pct([t["variants"][name]["share"] for t in hands.values()])
        lines.append(_row(name, *(f"{c['r_hand']} / {c['l_hand']}" for c in counts), f"{overall:.2f} %"))
    lines += ["", "The wrist in the rig's own frames (flexion, radial deviation) [deg]:", ""]
    for n, t in hands.items():
        for hand, r in t.get("rig_wrist_deg", {}).items():
            if r["flagged_radial_median_max"]:
                lines.append(f"- {n} {hand}: hanging median {r['hanging_median']}, flagged frames' radial "
                             f"deviation median / max {r['flagged_radial_median_max']}")  # fmt: skip
    return "\n".join(lines) + "\n"


def pct(pairs) -> float:
    a = sum(p[0] for p in pairs)
    b = sum(p[1] for p in pairs)
    return 100.0 * a / max(b, 1)


def _row(*cells) -> str:
    return "| " + " | ".join(str(c) for c in cells) + " |"


def tables(sensed: dict, mocap: dict) -> str:
    files = sensed["files"]
    head = ("session", "files", "limb", "turn °", "fit p95 °", "tilt °", "soft tissue (c1, c2)",
            "files standing out (own − session)")  # fmt: skip
    lines = ["## Sessions: the hinge calibration found", "", _row(*head), _row(*["---"] * len(head))]
    for name, s in sensed["sessions"].items():
        for limb, d in s["limbs"].items():
            if d.get("turn_deg") is None:
                lines.append(_row(name, s["recordings"], limb, "— (bends too little)", "", "", "", ""))
                continue
            c = d["soft_tissue"]
            soft = "—" if c is None else f"({c[0]:+.2f}, {c[1]:+.2f})"
            out = ", ".join(f"{n} {x:+.0f}°" for n, lb, x in s["outliers"] if lb == limb) or "none"
            lines.append(_row(name, s["recordings"], limb, f"{d['turn_deg']:+.1f}", f"{d['p95_deg']:.1f}",
                              f"{d['tilt_deg']:+.0f}", soft, out))  # fmt: skip
    n = len(files)
    ok = {k: sum(f[k]["ok"] for f in files.values()) for k in ("old", "legacy")}
    share = {k: pct([f[k]["share"] for f in files.values()]) for k in ("old", "legacy")}
    now_ok = sum(f["ok"] for f in files.values())
    now = pct([f["share"] for f in files.values()])
    lines += [
        "", "## The 52 sensed unit motions: verdicts", "",
        _row("pipeline", "files passing", "bone-frames flagged (sphere + twist)"), _row("---", "---", "---"),
        _row("before: frame-0 calibration, editing limits, 2°, min run 1", f"{ok['old']} / {n}",
             f"{share['old']:.2f} %"),
        _row("the authors' lunes (±4°, 0–132°, forearms and shanks only), 2°", f"{ok['legacy']} / {n}",
             f"{share['legacy']:.2f} %"),
        _row("**default now**: session calibration, anatomy, 5°, min run 3", f"**{now_ok} / {n}**",
             f"**{now:.2f} %**"),
        "", "Files that stay invalid (default pipeline): bone, frames, runs, largest angle beyond it:", "",
        _row("file", "bone", "frames", "runs", "max °", "own hinge − session's (r_arm, l_arm)"),
        _row(*["---"] * 6),
    ]  # fmt: skip
    for name, f in files.items():
        own = ", ".join(
            f"{f['own_minus_session_deg'].get(limb, float('nan')):+.0f}" for limb in ("r_arm", "l_arm")
        )
        for b, v in f["violations"].items():
            runs = ", ".join(f"{a}–{c - 1}" for a, c in v["runs"][:3])
            lines.append(
                _row(name, b + (" (twist)" if v["twist"] else ""), v["frames"], runs, v["max_deg"], own)
            )
    head = ("take", "frames", "flagged before", "flagged now", "hinge turns °", "standing neutral °",
            "floor cm", "verdict now")  # fmt: skip
    lines += ["", "## Optical mocap (CMU): verdicts", "", _row(*head), _row(*["---"] * len(head))]
    for name, f in mocap.items():
        turns = ", ".join(f"{k} {v:+.0f}" for k, v in f["turns_deg"].items())
        neutral = ", ".join(f"{k} {v:.0f}" for k, v in f["neutral_deg"].items()) or "—"
        floor = "—" if f["floor_m"] is None else f"{100 * f['floor_m']:+.1f}"
        bad = "; ".join(f"{b} {v['frames']} fr ≤{v['max_deg']}°" for b, v in f["violations"].items())
        verdict = (
            "OK" if f["ok"] else "FAILED: " + ", ".join(filter(None, [bad, ", ".join(f["failed_checks"])]))
        )
        lines.append(_row(name, f["frames"], f"{pct([f['old_share']]):.1f} %", f"{pct([f['share']]):.2f} %",
                          turns, neutral, floor, verdict))  # fmt: skip
    before = pct([f["old_share"] for f in mocap.values()])
    after = pct([f["share"] for f in mocap.values()])
    lines += ["", f"Overall CMU bone-frames flagged: before {before:.1f} %, now {after:.2f} %."]
    return "\n".join(lines) + "\n"


def pictures(sensed: dict, out: Path) -> list[Path]:
    from motionsphere.sphere import render

    written = []
    worst = sorted(
        sensed["files"].items(), key=lambda kv: -sum(v["frames"] for v in kv[1]["violations"].values())
    )
    cases = dict(FIGURES)
    for name, f in worst[:3]:
        if f["violations"]:
            bone = max(f["violations"], key=lambda b: f["violations"][b]["frames"])
            limb = next(k for k, (u, lo) in ms.sphere.LIMBS.items() if bone in (u, lo))
            cases[f"worst_{name.replace('/', '_')}"] = (f"{name}.txt", limb)
    for tag, (rel, limb) in cases.items():
        src = ms.load(SENSED / rel)
        now = ms.to_humanoid(src)
        raw = ms.to_humanoid(src, calibration="none")
        written.append(render.render_limb(now, limb, out / f"validation_{tag}.png", overwrite=True))
        written.append(render.render_limb(raw, limb, out / f"validation_{tag}_legacy.png", mode="legacy",
                                          tolerance_deg=2.0, overwrite=True))  # fmt: skip
    return written


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("-o", "--out", type=Path, default=Path("study-validation"))
    ap.add_argument("--no-pictures", action="store_true")
    args = ap.parse_args(argv)
    warnings.simplefilter("ignore")  # the readers' notes (60 Hz assumed, the extra row...)
    args.out.mkdir(parents=True, exist_ok=True)
    sensed, mocap, hands = sensed_study(), mocap_study(), hand_study()
    (args.out / "tables.md").write_text(tables(sensed, mocap) + "\n" + hand_table(hands), encoding="utf-8")
    (args.out / "results.json").write_text(
        json.dumps({"sensed": sensed, "mocap": mocap, "hands": hands}, indent=1), encoding="utf-8"
    )
    written = [] if args.no_pictures else pictures(sensed, args.out)
    files = sensed["files"]
    print(f"sensed: {sum(f['ok'] for f in files.values())} / {len(files)} files pass, "
          f"{pct([f['share'] for f in files.values()]):.2f} % of bone-frames flagged "
          f"(before {pct([f['old']['share'] for f in files.values()]):.2f} %); "
          f"files standing out (own hinge > {DISAGREE_DEG:g}° from the session's): "
          f"{sum(len(s['outliers']) for s in sensed['sessions'].values())}")  # fmt: skip
    print(f"mocap: {pct([f['share'] for f in mocap.values()]):.2f} % flagged (before "
          f"{pct([f['old_share'] for f in mocap.values()]):.1f} %)")  # fmt: skip
    print(f"wrote {args.out / 'tables.md'}, results.json and {len(written)} pictures")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
