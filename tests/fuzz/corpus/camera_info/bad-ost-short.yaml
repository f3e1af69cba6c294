image_width: 8
image_height: 6
projection_matrix:
  rows: 3
  cols: 4
  data: [10, 0, 4, -0.6, 0, 10, 3, 0, 0, 0, 1]
