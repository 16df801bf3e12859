camera_intrinsics:
  width: 540
  height: 960
  model: [750, 751, 270, 490]
