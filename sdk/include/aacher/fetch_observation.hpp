// Header-only C++17 helper: Gymnasium-Robotics' Fetch observation (fetch_env.py, generate_mujoco_observations)
// written from a simulator's state, so every Fetch env, whatever its engine, has the same layout and the same
// Euler angles.
#ifndef AACHER_FETCH_OBSERVATION_HPP
#define AACHER_FETCH_OBSERVATION_HPP

#include <cmath>
#include <cstdint>

namespace aacher::sdk {

// Observation sizes: with an object (Push, Slide, PickAndPlace), and without (Reach).
constexpr uint32_t kFetchObservationDim = 25;
constexpr uint32_t kFetchReachObservationDim = 10;

// Euler angles (radians) of a rotation matrix, as Gymnasium-Robotics' rotations.mat2euler computes them: the
// angles (e0, e1, e2) with R = Rx(e0) Ry(e1) Rz(e2), e1 in [-pi/2, pi/2]. R is row-major and maps the body's
// frame to the world's (MuJoCo's xmat, Bullet's basis). Where cos(e1) is below 4 epsilon, e0 is 0.
inline void mat2euler(const double R[9], double euler[3]) {
  const double cy = std::sqrt(R[8] * R[8] + R[5] * R[5]);
  const bool regular = cy > 4 * 2.220446049250313e-16;  // numpy's float64 eps
  euler[0] = regular ? -std::atan2(R[5], R[8]) : 0.0;
  euler[1] = -std::atan2(-R[2], cy);
  euler[2] = regular ? -std::atan2(R[1], R[0]) : -std::atan2(-R[3], R[4]);
}

// What a Fetch observation is made of, in the world frame. Velocities are per second; the writer multiplies
// them by the step time, as Gymnasium-Robotics does.
struct FetchState {
  double grip_pos[3] = {0, 0, 0};     // the grip site, metres
  double grip_velp[3] = {0, 0, 0};    // its linear velocity, m/s
  double finger_q[2] = {0, 0};        // the two finger joints' positions, metres
  double finger_qd[2] = {0, 0};       // their velocities, m/s
  double object_pos[3] = {0, 0, 0};   // the object's centre, metres (unused without an object)
  double object_rot[9] = {1, 0, 0, 0, 1, 0, 0, 0, 1};  // its orientation, row-major, body to world
  double object_velp[3] = {0, 0, 0};  // its linear velocity, m/s
  double object_velr[3] = {0, 0, 0};  // its angular velocity, rad/s
};

// Writes the observation and the achieved goal (3 values). With an object, 25 values: grip_pos, object_pos,
// object_pos - grip_pos, finger_q, mat2euler(object_rot), object_velp dt - grip_velp dt, object_velr dt,
// grip_velp dt, finger_qd dt; the achieved goal is object_pos. Without, 10: grip_pos, finger_q, grip_velp dt,
// finger_qd dt; the achieved goal is grip_pos. dt: seconds per env step.
inline void write_fetch_observation(const FetchState &s, bool has_object, double dt, float *observation,
                                    float *achieved_goal) {
  float *o = observation;
  auto put = [&o](double v) { *o++ = static_cast<float>(v); };
  double grip_velp[3];
  for (int k = 0; k < 3; ++k) grip_velp[k] = s.grip_velp[k] * dt;
  for (int k = 0; k < 3; ++k) put(s.grip_pos[k]);
  if (has_object) {
    double euler[3];
    mat2euler(s.object_rot, euler);
    for (int k = 0; k < 3; ++k) put(s.object_pos[k]);
    for (int k = 0; k < 3; ++k) put(s.object_pos[k] - s.grip_pos[k]);
    for (int k = 0; k < 2; ++k) put(s.finger_q[k]);
    for (int k = 0; k < 3; ++k) put(euler[k]);
    for (int k = 0; k < 3; ++k) put(s.object_velp[k] * dt - grip_velp[k]);
    for (int k = 0; k < 3; ++k) put(s.object_velr[k] * dt);
  } else {
    for (int k = 0; k < 2; ++k) put(s.finger_q[k]);
  }
  for (int k = 0; k < 3; ++k) put(grip_velp[k]);
  for (int k = 0; k < 2; ++k) put(s.finger_qd[k] * dt);
  const double *achieved = has_object ? s.object_pos : s.grip_pos;
  for (int k = 0; k < 3; ++k) achieved_goal[k] = static_cast<float>(achieved[k]);
}

}  // namespace aacher::sdk

#endif  // AACHER_FETCH_OBSERVATION_HPP
