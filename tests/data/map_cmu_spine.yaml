# motionsphere segment map: CMU (cgspeed BVH) with the chest taken from the lower spine joint
base: cmu
segments:
  chest: spine        # joint names match case-insensitively
  head: null          # no head segment
