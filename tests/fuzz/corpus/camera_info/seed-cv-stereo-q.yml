%YAML:1.0
---
image_width: 8
image_height: 6
Q: !!opencv-matrix
   rows: 4
   cols: 4
   dt: d
   data: [ 1., 0., 0., -4., 0., 1., 0., -3., 0., 0., 0., 10., 0., 0.,
       1.6666666666666667e+01, 0. ]
