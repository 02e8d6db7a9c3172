%YAML:1.0
---
image_width: 16
image_height: 12
K1: !!opencv-matrix
   rows: 3
   cols: 3
   dt: d
   data: [ 1.4826336875341980e+01, 0., 7.5000000000000000e+00, 0.,
       1.4826336875341980e+01, 5.5000000000000000e+00, 0., 0., 1. ]
D1: !!opencv-matrix
   rows: 1
   cols: 5
   dt: d
   data: [ 0., 0., 0., 0., 0. ]
K2: !!opencv-matrix
   rows: 3
   cols: 3
   dt: d
   data: [ 1.4826336875341980e+01, 0., 7.5000000000000000e+00, 0.,
       1.4826336875341980e+01, 5.5000000000000000e+00, 0., 0., 1. ]
D2: !!opencv-matrix
   rows:matrix
   rows: 1
   cols: 5
   dt: d
   data: [ 0., 0., 0., 0., 0. ]
R: !!opencv-matrix
   rows: 3
   cols: 3
   dt: d
   data: [ 1., 0., 0., 0., 1., 0., 0., 0., 1. ]
T: !!opencv-matrix
   rows: 3
   cols: 1
   dt: d
   data: [ -5.9999999999999998e-02, 0., 0. ]
R1: !!opencv-matrix
   rows: 3
   cols: 3
   dt: d
   data: [ 1., 0., 0., 0., 1., 0., 0., 0., 1. ]
R2: !!opencv-matrix
   rows: 3
   cols: 3
   dt: d
   data: [ 1., 0., 0., 0., 1., 0., 0., 0., 1. ]
P1: !!opencv-matrix
   rows: 3
   cols: 4
   dt: d
   data: [ 1.4826336875341980e+01, 0., 7.5000000000000000e+00, 0., 0.,
       1.4826336875300000000000000e+00, 0., 0., 0., 1.,
       0. ]
P2: !!opencv-matrix
   rows: 3
   cols: 4
   dt: d
   data: [ 1.4826336875341980e+01, 0., 7.5000000000000000e+00,
       -8.8958021252051878e-01, 0., 1.4826336875341980e+01,
       5.5000000000000000e+00, 0., 0., 0., 1., 0. ]
Q: !!opencv-matrix
   rows: 4
   cols: 4
   dt: d
   data: [ 1., 0., 0., -7.5000000000000000e+00, 0., 1., 0.,
       -5.5000000000000000e+00, 0., 0., 0., 1.4826336875341980e+01, 0.,
       0., 1.6666666666666668e+01, 0. ]
camera_height: 3.9966986367329560e-01
floor_plane: !!opencv-matrix
   rows: 1
   cols: 4
   dt: d
   data: [ 0., -8.6630131176082226e-01, -4.9952180857443917e-01,
       3.9966986367329560e-01 ]
