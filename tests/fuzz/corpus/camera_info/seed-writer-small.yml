height: 6
width: 8
distortion_model: "plumb_bob"
D: [0, 0, 0, 0, 0]
K: [10, 0, 4, 0, 10, 3, 0, 0, 1]
R: [1, 0, 0, 0, 1, 0, 0, 0, 1]
P: [10, 0, 4, -0.6, 0, 10, 3, 0, 0, 0, 1, 0]
binning_x: 1
binning_y: 1
