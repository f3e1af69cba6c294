height: 6
width: 8
P: [nan, 0, 4, -0.6, 0, 10, 3, 0, 0, 0, 1, 0]
