<?xml version="1.0"?>
<opencv_storage>
<imageSize>
  8 6</imageSize>
<P1 type_id="opencv-matrix">
  <rows>3</rows>
  <cols>4</cols>
  <dt>d</dt>
  <data>
    10. 0. 4. 0. 0. 10. 3. 0. 0. 0. 1. 0.</data></P1>
<P2 type_id="opencv-matrix">
  <rows>3</rows>
  <cols>4</cols>
  <dt>d</dt>
  <data>
    10. 0. 4. -6.0000000000000000e-01 0. 10. 3. 0. 0. 0. 1. 0.</data></P2>
</opencv_storage>
