# Kalibr camchain: a double-sphere fisheye (Usenko et al. 2018), 640x480 px.
# Example values for a fisheye with about 195 degrees of view; replace with
# your camera's `kalibr_calibrate_cameras` output (camchain-*.yaml).
cam0:
  camera_model: ds
  intrinsics: [-0.2, 0.59, 115.0, 115.0, 319.5, 239.5]
  distortion_model: none
  distortion_coeffs: []
  resolution: [640, 480]
  rostopic: /cam0/image_raw
