image_width: 8
image_height: 6
camera_name: narrow_stereo/right
camera_matrix:
  rows: 3
  cols: 3
  data: [10.1    ,  0.     ,  4.     ,
          0.     , 10.2    ,  3.     ,
          0.     ,  0.     ,  1.     ]
distortion_model: plumb_bob
distortion_coefficients:
  rows: 1
  cols: 5
  data: [-0.291507, 0.132209, 0.001917, -0.001161, 0.000000]
rectification_matrix:
  rows: 3
  cols: 3
  data: [ 0.99999677,  0.00071044, -0.00244162,
         -0.00070524,  0.99999748,  0.00212954,
          0.00244313, -0.00212781,  0.99999475]
projection_matrix:
  rows: 3
  cols: 4
  data: [10. ,  0. ,  4. , -0.6,
          0. , 10. ,  3. ,  0. ,
          0. ,  0. ,  1. ,  0. ]

