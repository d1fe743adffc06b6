# robot description: joint axes in the base frame at q = 0 (SI units, radians)
# An SRS arm with the published dimensions of the KUKA LBR iiwa 14 R820
# (KUKA data sheet: base to shoulder 0.36 m, shoulder to elbow 0.42 m, elbow to
# wrist 0.40 m, wrist to flange 0.126 m; axis ranges ±170°, ±120°, ±170°,
# ±120°, ±170°, ±120°, ±175°).  The axis directions and signs are this
# file's choice (z, y, z, -y, z, y, z at the stretched-up pose), not KUKA's
# zero convention; the flange frame is the base frame moved to the flange.
name: kuka_iiwa14_like
source: 'KUKA LBR iiwa 14 R820 data sheet dimensions (d1 0.36, d3 0.42, d5 0.40, d7 0.126 m)'
parameters:
  d1: 0.36
  d3: 0.42
  d5: 0.40
  d7: 0.126
joints:
- name: a1
  type: revolute
  axis: [0, 0, 1]
  point: [0, 0, d1]
  limits: [-2.9670597, 2.9670597]
- name: a2
  type: revolute
  axis: [0, 1, 0]
  point: [0, 0, d1]
  limits: [-2.0943951, 2.0943951]
- name: a3
  type: revolute
  axis: [0, 0, 1]
  point: [0, 0, d1]
  limits: [-2.9670597, 2.9670597]
- name: a4
  type: revolute
  axis: [0, -1, 0]
  point: [0, 0, d1 + d3]
  limits: [-2.0943951, 2.0943951]
- name: a5
  type: revolute
  axis: [0, 0, 1]
  point: [0, 0, d1 + d3]
  limits: [-2.9670597, 2.9670597]
- name: a6
  type: revolute
  axis: [0, 1, 0]
  point: [0, 0, d1 + d3 + d5]
  limits: [-2.0943951, 2.0943951]
- name: a7
  type: revolute
  axis: [0, 0, 1]
  point: [0, 0, d1 + d3 + d5]
  limits: [-3.0543262, 3.0543262]
home:
  position: [0, 0, d1 + d3 + d5 + d7]
  orientation: [1, 0, 0, 0]
