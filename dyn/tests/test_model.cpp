// The generated MJCF: MuJoCo keeps our mass, inertia axes, rotor geometry and motor lag; the
// error handler turns MuJoCo errors into exceptions (the process survives).
#include "fmpc/dyn/model.hpp"
#include "fmpc/dyn/mujoco_error.hpp"
#include "fmpc/dyn/rigid_body_swarm.hpp"

#include <gtest/gtest.h>
#include <mujoco/mujoco.h>

#include <string>

namespace fmpc::dyn {
namespace {

TEST(DynModel, InertiaMassAndActuatorsAreKeptAsGiven) {
  VehicleParams v;
  v.inertia = {0.003, 0.002, 0.004};  // deliberately not sorted: MuJoCo must not reorder the axes
  MujocoModel model(swarm_mjcf(v, 2, 0.001, false));
  const mjModel* m = model.model();
  ASSERT_EQ(m->nu, 8);
  ASSERT_EQ(m->na, 8);
  for (int i = 0; i < 2; ++i) {
    const int b = mj_name2id(m, mjOBJ_BODY, ("quad" + std::to_string(i)).c_str());
    ASSERT_GE(b, 0);
    EXPECT_DOUBLE_EQ(m->body_mass[b], v.mass);
    for (int k = 0; k < 3; ++k) EXPECT_DOUBLE_EQ(m->body_inertia[3 * b + k], v.inertia[k]) << "axis " << k;
    EXPECT_DOUBLE_EQ(m->body_iquat[4 * b], 1.0);  // principal axes = body axes
    for (int k = 0; k < 3; ++k) EXPECT_DOUBLE_EQ(m->body_ipos[3 * b + k], 0.0);
  }
  for (int a = 0; a < m->nu; ++a) {
    EXPECT_EQ(m->actuator_dyntype[a], mjDYN_FILTER);
    EXPECT_DOUBLE_EQ(m->actuator_dynprm[a * mjNDYN], v.motor_time_constant);
    EXPECT_DOUBLE_EQ(m->actuator_ctrlrange[2 * a + 1], v.rotor_thrust_max);
    EXPECT_DOUBLE_EQ(m->actuator_gear[6 * a + 2], 1.0);
    EXPECT_DOUBLE_EQ(std::abs(m->actuator_gear[6 * a + 5]), v.yaw_moment_coefficient);
  }
  EXPECT_DOUBLE_EQ(m->opt.timestep, 0.001);
  EXPECT_DOUBLE_EQ(m->opt.gravity[2], -v.gravity);
}

TEST(DynModel, BadXmlIsAnExceptionWithMujocosMessage) {
  try {
    MujocoModel model("<mujoco><worldbody><body><geom type=\"nonsense\"/></body></worldbody></mujoco>");
    FAIL() << "a bad model loaded";
  } catch (const MujocoError& e) {
    EXPECT_NE(std::string(e.what()).find("nonsense"), std::string::npos) << e.what();
  }
}

TEST(DynModel, MujocoErrorInsideTheEngineIsAnExceptionNotAnExit) {
  // A valid model whose data stack is too small: mj_forward calls mju_error("Stack overflow"),
  // which by default prints and exits the process.
  MujocoModel model(swarm_mjcf(VehicleParams{}, 1, 0.001, false));
  mjModel* m = model.model();
  m->nstack = 2;
  mjData* small = nullptr;
  try {
    small = mj_makeData(m);
    mj_forward(m, small);
    FAIL() << "no error raised";
  } catch (const MujocoError& e) {
    EXPECT_NE(std::string(e.what()).find("Stack overflow"), std::string::npos) << e.what();
  }
  if (small != nullptr) mj_deleteData(small);
  EXPECT_TRUE(true) << "still alive";
}

TEST(DynModel, SwarmSetupRejectsBadSettingsBeforeTouchingMujoco) {
  SwarmSettings s;
  s.vehicle.mass = 0.0;
  EXPECT_THROW(RigidBodySwarm(2, s), std::invalid_argument);
  EXPECT_THROW(RigidBodySwarm(0, SwarmSettings{}), std::invalid_argument);
}

}  // namespace
}  // namespace fmpc::dyn
