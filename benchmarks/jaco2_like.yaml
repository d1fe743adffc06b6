# A Kinova Jaco 2-like 6R arm (curved 60° wrist) from Kinova's published D-H
# parameters (D1 0.2755, D2 0.41, D3 0.2073, D4 = D5 0.0741, D6 0.16, e2 0.0098,
# aa = 30°; d4 = D3 + k D4, d5 = k (D4 + D5), d6 = k D5 + D6, k = sin 30° / sin 60°),
# the same table as tests/test_ik_general.py's _jaco_like(): no
# closed-form family applies, derive generates the general 6R IK.
name: jaco2_like
source: Kinova Jaco 2 6-DOF D-H (benchmarks/general_6r_speed.py)
dh:
  convention: standard
  joints:
  - {name: joint_1, type: revolute, d: 0.2755, a: 0.0, alpha: pi/2}
  - {name: joint_2, type: revolute, d: 0.0, a: 0.41, alpha: pi}
  - {name: joint_3, type: revolute, d: -0.0098, a: 0.0, alpha: pi/2}
  - {name: joint_4, type: revolute, d: -0.2500816549469513, a: 0.0, alpha: pi/3}
  - {name: joint_5, type: revolute, d: -0.08556330989390253, a: 0.0, alpha: pi/3}
  - {name: joint_6, type: revolute, d: -0.20278165494695127, a: 0.0, alpha: pi}
