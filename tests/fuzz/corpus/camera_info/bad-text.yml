height: six
width: 8
P: [10, 0, x, -0.6]
- 1
