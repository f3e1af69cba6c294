header:
  seq: 4804
  stamp:
    secs: 1621364063
    nsecs:  10250832
  frame_id: "camera"
height: 1080
width: 1440
distortion_model: "plumb_bob"
D:
- -0.29
- 0.13
- 0.0
K: [1765.9, 0.0, 761.5, 0.0, 1767.8, 473.4, 0.0, 0.0, 1.0]
R: [1, 0, 0,
    0, 1, 0,
    0, 0, 1]
P: [1739.841467996796, 0.0, 790.8899154663086, -104.7332943357971, 0.0, 1739.841467996796, 459.0037231445312, 0.0, 0.0, 0.0, 1.0, 0.0]  # rectified
binning_x: 1
roi:
  x_offset: 0
  do_rectify: False
