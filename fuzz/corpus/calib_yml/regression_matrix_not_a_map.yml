%YAML:1.0
---
image_width: 16
image_height: 12
K1: !!ta: [ 1., 0., 0., 0., 1., 0., 0., 0., 1. ]
R2: !!opencm-matrix
   rows: 3
   cols: 3
   dt: d
   data: [ 1., 0., 0., 0., 1., 0., 0., 0., 2. ]
P1: !!opencv-matrix
   rows: 3
   cols: 4
   dt: d
   data: [ 1.4826336875341980e+01, 0., 7.5000000000000000e+00, 0., 0.,
       1.4826336875341980e+01, 5.5000000000000000e+00, 0., 0., 0., 1.,
       0. ]
P2: !!opa_height: 3.9966986367329560e-01
floor_plane: !!opencv-matrix
   rows: 1
   cols: 4
   dt: d
   data: [ 0., -8.6630131176082226e-01, -4.9952180857443917e-01,
       3.9966986367329560e-01 ]
