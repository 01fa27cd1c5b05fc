# The simulated actuators and stages of ctrkit's control loop (docs/plant-format.md).
# Each joint is a mass driven by its PID through acceleration and velocity limits,
# with viscous and Coulomb friction, hard stops at the joint limits and a quantized
# encoder. The gains put the closed loop's natural frequency at 6 Hz with damping
# 0.7: the slave bandwidth stays under 10 Hz, as the paper's.
rotation:            # every tube's rotation stage (rad)
  max_velocity: 10.0          # rad/s
  max_acceleration: 200.0     # rad/s^2
  viscous: 2.0                # 1/s
  coulomb: 0.05               # rad/s^2
  encoder_resolution: 1.0e-4  # rad per count
  kp: 1421.0                  # 1/s^2  ((2 pi 6 Hz)^2)
  ki: 2000.0                  # 1/s^3
  kd: 53.0                    # 1/s    (2 * 0.7 * 2 pi 6 Hz)
translation:         # every translation stage (m)
  max_velocity: 0.1           # m/s
  max_acceleration: 4.0       # m/s^2
  viscous: 2.0
  coulomb: 0.001
  encoder_resolution: 1.0e-6  # m per count
  kp: 1421.0
  ki: 2000.0
  kd: 53.0
