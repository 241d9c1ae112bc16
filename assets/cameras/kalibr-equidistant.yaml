# Kalibr camchain: a pinhole camera with equidistant (Kannala-Brandt)
# distortion, 640x480 px, its principal point off the image centre.
cam0:
  camera_model: pinhole
  intrinsics: [138.0, 138.2, 321.3, 238.6]
  distortion_model: equidistant
  distortion_coeffs: [0.021, -0.0062, 0.0011, -0.00008]
  resolution: [640, 480]
  rostopic: /cam0/image_raw
