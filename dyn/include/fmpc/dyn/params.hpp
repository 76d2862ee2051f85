// fmpc::dyn settings: the vehicle (rigid body, rotors, motors, drag), the low-level cascade's
// gains and saturations, the disturbances, and the swarm's rates and feed mode. Plain Eigen,
// no MuJoCo: sim/ and apps/ read and fill these. Defaults are a Parrot Bebop 2 class vehicle;
// docs/dynamics.md gives every number's source. validate() names the field and the value.
#pragma once

#include <Eigen/Core>
#include <cstdint>

namespace fmpc::dyn {

//! The rigid body and its four rotors (X configuration, rotor 0 front-right, then counter-
//! clockwise seen from above: front-left, rear-left, rear-right). Body frame: x forward,
//! y left, z up (FLU); the world frame is ENU with gravity along -z.
struct VehicleParams {
  double mass = 0.5;                                              //!< [kg]
  Eigen::Vector3d inertia{0.00192, 0.00185, 0.00334};            //!< principal Ixx Iyy Izz [kg m^2]
  double arm_x = 0.088;                                           //!< rotor |x| in the body frame [m]
  double arm_y = 0.115;                                           //!< rotor |y| in the body frame [m]
  double rotor_thrust_min = 0.0;                                  //!< per rotor [N]
  double rotor_thrust_max = 2.5;                                  //!< per rotor [N] (T/W about 2)
  double motor_time_constant = 0.02;                              //!< first-order thrust lag [s]
  double yaw_moment_coefficient = 0.0102;                         //!< yaw torque / thrust [m]
  double linear_drag = 0.05;                                      //!< rotor drag [N s/m]
  double quadratic_drag = 0.0143;                                 //!< body drag 0.5 rho Cd S [N s^2/m^2]
  double gravity = 9.81;                                          //!< [m/s^2]

  double hover_thrust() const { return mass * gravity / 4.0; }    //!< per rotor [N]
  void validate() const;
};

//! Cascade: position (optional) -> velocity (PI) -> acceleration -> thrust + attitude
//! (geometric, Lee et al. 2010) -> body torques -> rotor thrusts (mixer). Attitude gains are
//! given as natural frequency and damping of each axis (k_R = J w^2, k_W = 2 zeta w J).
struct LowLevelGains {
  double position_gain = 2.0;           //!< K_p [1/s], feed mode kPosition only
  double velocity_gain = 5.0;           //!< K_v [1/s]
  double velocity_integral_gain = 3.0;  //!< K_i [1/s^2]
  double integral_limit = 2.0;          //!< bound on |K_i * integral| per axis [m/s^2]
  double integral_error_band = 0.2;     //!< velocity error clipped to +-this before integrating [m/s]
  double max_velocity_setpoint = 6.0;   //!< per axis, after the position loop [m/s]
  double max_tilt = 0.61;               //!< [rad] (35 deg): bounds horizontal acceleration
  double max_climb_acceleration = 6.0;  //!< [m/s^2] upward
  double max_sink_acceleration = 5.0;   //!< [m/s^2] downward, < g so the thrust stays > 0
  double attitude_frequency = 20.0;     //!< roll / pitch natural frequency [rad/s]
  double attitude_damping = 0.9;        //!< roll / pitch damping ratio [-]
  double yaw_frequency = 6.0;           //!< [rad/s]
  double yaw_damping = 0.9;             //!< [-]
  double thrust_headroom = 0.9;         //!< collective bounded by this fraction of 4 f_max [-]
  void validate() const;
};

//! Wind (constant + gusts) acts through the drag terms; noise corrupts what the low-level
//! controller sees of its own state (not what the swarm reports as the true pose).
struct Disturbances {
  Eigen::Vector3d wind = Eigen::Vector3d::Zero();  //!< constant wind velocity [m/s]
  double gust_stddev = 0.0;             //!< stationary std. dev. of each gust axis [m/s]
  double gust_time_constant = 2.0;      //!< Gauss-Markov correlation time [s]
  double position_noise = 0.0;          //!< std. dev. of the seen position, per axis [m]
  double velocity_noise = 0.0;          //!< std. dev. of the seen velocity, per axis [m/s]
  double attitude_noise = 0.0;          //!< std. dev. of the seen attitude, per axis [rad]
  std::uint64_t seed = 1;               //!< gusts and noise are reproducible from this
  void validate() const;
};

//! How the MPC's velocity commands reach the vehicle (Sec. 4.2 vs 4.3 of the paper).
enum class FeedMode {
  kVelocity,  //!< velocity setpoints straight to the velocity loop (the Bebops of Sec. 4.3)
  kPosition,  //!< velocities Euler-integrated at reference_period into a position reference
              //!< for the position loop (the paper's RotorS set-up of Sec. 4.2)
};

struct SwarmSettings {
  VehicleParams vehicle;
  LowLevelGains gains;
  Disturbances disturbances;
  FeedMode feed = FeedMode::kVelocity;
  //! kPosition: where each control period's Euler integration starts. true: at the measured
  //! position when the command arrives, p_ref(t) = x(t_k) + sum T_r u(k) (the "estimated
  //! position" one kinematic step ahead); false: a running sum over the whole flight, which
  //! winds up whenever the vehicle cannot follow (saturation) -- docs/dynamics.md.
  bool reference_from_measured = true;
  bool position_feedforward = true;   //!< kPosition: add the commanded velocity to the position
                                      //!< loop's output (false: a pose-only reference, as RotorS
                                      //!< given only a pose)
  //! Command shaping (issue 5): 0 holds each command as a step (the default). > 0: within each
  //! period the command signal moves linearly from the previous command to the new one over
  //! this time [s] (then holds), and its slope goes to the velocity loop as acceleration
  //! feed-forward. Pairs with the MPC's acceleration_limit (slopes within the vehicle's reach).
  double command_ramp_time = 0.0;
  double physics_dt = 0.001;          //!< MuJoCo time step [s]
  double control_dt = 0.002;          //!< low-level controller period, multiple of physics_dt [s]
  double reference_period = 0.01;     //!< T_r, kPosition Euler integration [s], multiple of physics_dt
  bool rk4 = false;                   //!< MuJoCo integrator: RK4 instead of semi-implicit Euler
  void validate() const;
};

}  // namespace fmpc::dyn
