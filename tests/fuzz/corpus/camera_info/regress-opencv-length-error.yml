%YAML:1.0
---
imageSize: [ 8, 6 ]
R1: !!opencv-matrix
   rows: 3
   cols: 3
   dt: d
   data: [ 1., 0., 0., 0., 1., 0., 0., 0., 1. ]
P1: !!opencv-matrix
   rows: 3
   cols: 4
   dt: d
   :aat [d 10., 0., 4., 0., 0., 10., 3., 0., 0., 0.,‡Œ—”ﬂœ—Ë]
Q: !!opencv-mat1ix
   rows: 4
   cols: 4
   dt: d
   data: [ 1., 0., 0., -4., 0., 1., 0., -3., 0., 0., 0., 10., 0., camera_matrix:0.,
       1.6666666666666667e+01, 0. ]
