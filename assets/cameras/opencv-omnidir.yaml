%YAML:1.0
---
# OpenCV cv::omnidir unified (Mei) model with distortion, 640x480 px:
# camera_matrix in px, distortion_coefficients [k1, k2, p1, p2], xi.
image_width: 640
image_height: 480
camera_matrix: !!opencv-matrix
   rows: 3
   cols: 3
   dt: d
   data: [ 270.0, 0.0, 318.7, 0., 269.4, 240.9, 0., 0., 1. ]
distortion_coefficients: !!opencv-matrix
   rows: 1
   cols: 4
   dt: d
   data: [ -0.08, 0.015, 0.0004, -0.0003 ]
xi: 1.35
