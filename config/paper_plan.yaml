# Paper's straight walk (Fig. 7): 4 steps of 20 cm, t_step = 0.8 s, then rest.
# double_support: a 0.1 s ZMP transfer centred on each step switch (the paper: 0, an
# instantaneous jump, which a stiff position-controlled robot cannot realise; see resource/docs/design.md).
# Format: cp_walking/core/plan/footsteps.py module docstring. Units: m, rad, s.
plan:
  initial: {left: {x: 0.0, y: 0.1, yaw: 0.0}, right: {x: 0.0, y: -0.1, yaw: 0.0}}
  t_init: 0.8
  t_final: 1.5
  double_support: 0.1
  steps:
    - {side: right, x: 0.2, y: -0.1, yaw: 0.0, duration: 0.8}
    - {side: left, x: 0.4, y: 0.1, yaw: 0.0, duration: 0.8}
    - {side: right, x: 0.6, y: -0.1, yaw: 0.0, duration: 0.8}
    - {side: left, x: 0.8, y: 0.1, yaw: 0.0, duration: 0.8}
