# PUMA 560 as its standard (distal) D-H table, A_i = Rz(theta_i) Tz(d) Tx(a) Rx(alpha).
# The loader converts it to screw axes for the poe, quaternion and dualquat
# formulations and keeps the table for the dh formulation. The same arm as screw
# axes is shared/robots/puma560.yaml (the tests check the two agree).
name: puma560
source: 'PyPI roboticstoolbox-python: roboticstoolbox/models/DH/Puma560.py (std DH, d1=0.6718)'
dh:
  convention: standard
  joints:
  - {name: joint_1, type: revolute, d: 0.67183, a: 0, alpha: pi/2, limits: [-2.792527, 2.792527]}
  - {name: joint_2, type: revolute, d: 0, a: 0.4318, alpha: 0, limits: [-0.785398, 3.926991]}
  - {name: joint_3, type: revolute, d: 0.15005, a: 0.0203, alpha: -pi/2, limits: [-3.926991, 0.785398]}
  - {name: joint_4, type: revolute, d: 0.4318, a: 0, alpha: pi/2, limits: [-1.919862, 2.96706]}
  - {name: joint_5, type: revolute, d: 0, a: 0, alpha: -pi/2, limits: [-1.745329, 1.745329]}
  - {name: joint_6, type: revolute, d: 0, a: 0, alpha: 0, limits: [-4.642576, 4.642576]}
