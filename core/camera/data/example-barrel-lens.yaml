%YAML 1.2
---
image_width: 320
image_height: 240
camera_matrix: !!opencv-matrix
   rows: 3
   cols: 3
   dt: d
   data: [ 233.07375470031312, 0., 163.5, 0., 226.21864426795096, 116.5,
       0., 0., 1. ]
distortion_model: plumb_bob
distortion_coefficients: !!opencv-matrix
   rows: 1
   cols: 5
   dt: d
   data: [ -0.28000000000000003, 0.080000000000000002, 0.001, -0.0015,
       0. ]
