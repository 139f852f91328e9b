# the short form: segment keys at the top, over the detected map
chest: Spine
