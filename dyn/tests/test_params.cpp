// Settings validation: every bad field is named with its value.
#include "fmpc/dyn/params.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <stdexcept>
#include <string>

namespace fmpc::dyn {
namespace {

std::string message_of(const SwarmSettings& s) {
  try {
    s.validate();
  } catch (const std::invalid_argument& e) {
    return e.what();
  }
  return "";
}

TEST(DynParams, DefaultsAreValid) { EXPECT_NO_THROW(SwarmSettings{}.validate()); }

TEST(DynParams, BadFieldsAreNamedWithTheirValue) {
  SwarmSettings s;
  s.vehicle.mass = -0.5;
  EXPECT_NE(message_of(s).find("vehicle.mass: -0.5"), std::string::npos) << message_of(s);
  s = {};
  s.vehicle.rotor_thrust_max = 1.0;  // 4 N < m g
  EXPECT_NE(message_of(s).find("vehicle.rotor_thrust_max: 1 cannot lift"), std::string::npos) << message_of(s);
  s = {};
  s.vehicle.inertia.z() = 0.01;  // Ixx + Iyy < Izz
  EXPECT_NE(message_of(s).find("triangle"), std::string::npos) << message_of(s);
  s = {};
  s.control_dt = 0.0015;  // not a multiple of 0.001
  EXPECT_NE(message_of(s).find("control_dt: 0.0015 must be a multiple of physics_dt"), std::string::npos)
      << message_of(s);
  s = {};
  s.physics_dt = 0.03;
  EXPECT_NE(message_of(s).find("physics_dt: 0.03"), std::string::npos) << message_of(s);
  s = {};
  s.disturbances.wind.y() = std::nan("");
  EXPECT_NE(message_of(s).find("disturbances.wind[1]"), std::string::npos) << message_of(s);
  s = {};
  s.gains.max_tilt = 2.0;
  EXPECT_NE(message_of(s).find("gains.max_tilt: 2"), std::string::npos) << message_of(s);
  s = {};
  s.command_ramp_time = -0.1;
  EXPECT_NE(message_of(s).find("command_ramp_time: -0.1"), std::string::npos) << message_of(s);
  s.command_ramp_time = std::nan("");
  EXPECT_NE(message_of(s).find("command_ramp_time: nan"), std::string::npos) << message_of(s);
}

}  // namespace
}  // namespace fmpc::dyn
