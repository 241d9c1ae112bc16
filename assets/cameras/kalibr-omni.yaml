# Kalibr camchain: unified (Mei) camera model, exact for a central hyperbolic mirror.
# Source: omni-keeper scene: hyperbolic mirror a^2 = 233.3 mm^2, b^2 = 1135.7 mm^2, rim 9 mm; sensor 640x480 px, pitch 0.0075 mm; focal length f = 10 mm
# Units: intrinsics [xi (unitless), fu (px), fv (px), pu (px), pv (px)];
# distortion_coeffs [k1, k2, r1, r2] unitless (zero: the model is exact);
# resolution [width, height] in px. Pixel centres at integer coordinates:
# pu = width/2 - 0.5, pv = height/2 - 0.5.
# Camera frame: origin at the mirror focus F_m = (0, 0, c) of the mirror frame
# (X robot forward, Y left, Z up); x = -Y, y = -X, z = -(Z - c): x image right,
# y image down, z towards the image centre (straight down).
cam0:
  camera_model: omni
  intrinsics: [0.995652564859791, 124.19318348172105, 124.19318348172105, 319.5, 239.5]
  distortion_model: radtan
  distortion_coeffs: [0.0, 0.0, 0.0, 0.0]
  resolution: [640, 480]
  # Placeholder: the image topic of your bag.
  rostopic: /cam0/image_raw
