%YAML:1.0
---
# OpenCV cv::fisheye (Kannala-Brandt) model, 640x480 px: camera_matrix
# [fx, s, cx; 0, fy, cy; 0, 0, 1] in px (pixel centres at integers),
# distortion_coefficients [k1, k2, k3, k4] of theta_d = theta (1 + k1 theta^2
# + ... + k4 theta^8), `model: fisheye` (cv::fisheye::calibrate's K and D).
model: fisheye
image_width: 640
image_height: 480
camera_matrix: !!opencv-matrix
   rows: 3
   cols: 3
   dt: d
   data: [ 142.5, 0., 319.5, 0., 142.5, 239.5, 0., 0., 1. ]
distortion_coefficients: !!opencv-matrix
   rows: 1
   cols: 4
   dt: d
   data: [ -0.013, 0.021, -0.011, 0.0019 ]
