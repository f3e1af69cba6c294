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
   data: [ 10., 0., 4., 0., 0., 10., 3., 0., 0., 0., 1., 0. ]
P2: !!opencv-matrix
   rows: 60000
   cols: 60000
   dt: d
   data: [ 10., 0., 4., -6.0000000000000000e-01, 0., 10., 3., 0., 0., 0.,
       1., 0. ]
Q: !!opencv-matrix
   rows: 4
   cols: 4
   dt: d
   data: [ 1., 0., 0., -4., 0., 1., 0., -3., 0., 0., 0., 10., 0., 0.,
       1.6666666666666667e+01, 0. ]
