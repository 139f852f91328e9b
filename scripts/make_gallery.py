"""Regenerate the Motion-Sphere picture gallery in docs/gallery/ from the authors' real unit motions.

Run from the project root::

    .venv/bin/python scripts/make_gallery.py [--data ../shared/data] [--out docs/gallery]

The motions are read from ``../shared/data/openia-unit-motions`` (never copied into the repo),
mapped onto the humanoid with ``motionsphere.to_humanoid``, and drawn with
:mod:`motionsphere.sphere.render`. The pictures (see docs/gallery/README.md):

1. the right upper arm of a right-arm hook (``RHS_UM05``);
2. the right lower leg of a right-foot unit motion (``RF_UM12``), whose sensed knee leaves its
   hinge (the paper's Fig. 9 (a));
3. the right arm's limb sphere (upper and lower arm together);
4. before/after an edit: the upper arm raised 25° at the hook's peak with ``rotate_joint``, spread
   over the hook by ``edit_with_layer`` (the paper's Fig. 10);
5. sensed vs repaired: the same knee brought back into its KCA by
   ``motionsphere.sphere.repair`` (the paper's Fig. 9 (a) vs (b));
6. the full-body sheet of the hook (both arms, both legs, the trunk).
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

import motionsphere as ms
from motionsphere.edit import edit_with_layer, rotate_joint
from motionsphere.sphere.render import bone_scene, render_body, render_limb, render_scene_file
from motionsphere.sphere.trajectory import trajectories

ROOT = Path(__file__).resolve().parents[1]
ARM = ("openia-unit-motions", "right-arm", "RHS_UM05.txt")
LEG = ("openia-unit-motions", "right-foot", "RF_UM12.txt")


def load(data: Path, parts: tuple[str, ...]) -> ms.Motion:
    """A unit motion on the humanoid; exits with a clear message when the data is missing."""
    path = data.joinpath(*parts)
    if not path.is_file():
        sys.exit(f"make_gallery: {path} not found; the shared data folder must sit next to the project")
    return ms.to_humanoid(ms.load(path))


def raised_hook(motion: ms.Motion) -> tuple[ms.Motion, int]:
    """The hook with the upper arm raised 25° (flexion) at its peak, spread over the whole punch."""
    swing = trajectories(motion, bones=["r_upper_arm"])["r_upper_arm"].swing
    peak = int(np.argmax(swing))
    window = (0, motion.num_frames - 1)
    edited = edit_with_layer(
        motion, peak, lambda m: rotate_joint(m, "r_upper_arm", "flexion", 25.0, degrees=True),
        scope="range", window=window,
    )  # fmt: skip
    return edited, peak


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--data", type=Path, default=ROOT.parent / "shared" / "data")
    ap.add_argument("--out", type=Path, default=ROOT / "docs" / "gallery")
    ap.add_argument("--dpi", type=int, default=130)
    args = ap.parse_args(argv)
    out: Path = args.out
    out.mkdir(parents=True, exist_ok=True)
    arm, leg = load(args.data, ARM), load(args.data, LEG)
    opts = {"overwrite": True, "dpi": args.dpi}
    made: list[Path] = []
    t0 = time.perf_counter()

    scene = bone_scene(arm, "r_upper_arm")
    made.append(
        render_scene_file(
            [scene], out / "r_upper_arm_RHS_UM05.png", title="RHS_UM05: right upper arm", **opts
        )
    )
    scene = bone_scene(leg, "r_lower_leg")
    made.append(
        render_scene_file(
            [scene], out / "r_lower_leg_RF_UM12.png", title="RF_UM12: right lower leg (sensed)", **opts
        )
    )
    made.append(
        render_limb(arm, "right_arm", out / "right_arm_RHS_UM05.png", title="RHS_UM05: right arm", **opts)
    )

    edited, peak = raised_hook(arm)
    scene = bone_scene(edited, "r_upper_arm", compare=arm, names=("edited", "sensed"))
    made.append(render_scene_file(
        [scene], out / "edit_r_upper_arm_RHS_UM05.png",
        title=f"RHS_UM05: upper arm raised 25° at frame {peak}, spread by edit_with_layer", **opts,
    ))  # fmt: skip

    from motionsphere.sphere.repair import repair

    fixed, report = repair(leg)
    scene = bone_scene(fixed, "r_lower_leg", compare=leg, names=("repaired", "sensed"))
    made.append(render_scene_file(
        [scene], out / "repair_r_lower_leg_RF_UM12.png", title="RF_UM12: right lower leg, sensed vs repaired",
        **opts,
    ))  # fmt: skip
    made.append(render_body(arm, out / "body_RHS_UM05.png", title="RHS_UM05: full body", **opts))

    for path in made:
        name = path.relative_to(ROOT) if path.is_relative_to(ROOT) else path
        print(f"{name}  {path.stat().st_size / 1024:.0f} KiB")
    print(f"{len(made)} pictures in {time.perf_counter() - t0:.1f} s")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
