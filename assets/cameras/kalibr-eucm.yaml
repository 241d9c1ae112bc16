# Kalibr camchain: an enhanced unified (EUCM) fisheye, 640x480 px.
cam0:
  camera_model: eucm
  intrinsics: [0.6, 1.1, 135.0, 135.0, 319.5, 239.5]
  distortion_model: none
  distortion_coeffs: []
  resolution: [640, 480]
  rostopic: /cam0/image_raw
