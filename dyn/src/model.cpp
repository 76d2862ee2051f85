#include "fmpc/dyn/model.hpp"

#include "fmpc/dyn/mujoco_error.hpp"

#include <mujoco/mujoco.h>

#include <array>
#include <cstring>
#include <sstream>

namespace fmpc::dyn {
namespace {

// One colour per vehicle (cycled), as the paper's figures distinguish quadcopters by colour.
constexpr std::array<std::array<float, 4>, 8> kPalette = {{{0.12f, 0.47f, 0.71f, 1.0f},
                                                          {1.0f, 0.50f, 0.05f, 1.0f},
                                                          {0.17f, 0.63f, 0.17f, 1.0f},
                                                          {0.58f, 0.40f, 0.74f, 1.0f},
                                                          {0.84f, 0.15f, 0.16f, 1.0f},
                                                          {0.55f, 0.34f, 0.29f, 1.0f},
                                                          {0.89f, 0.47f, 0.76f, 1.0f},
                                                          {0.09f, 0.75f, 0.81f, 1.0f}}};

}  // namespace

std::array<float, 4> vehicle_colour(int i) {
  return kPalette[static_cast<std::size_t>(i < 0 ? 0 : i) % kPalette.size()];
}

std::string swarm_mjcf(const VehicleParams& v, int count, double physics_dt, bool rk4) {
  std::ostringstream x;
  x.precision(17);
  const double kx = v.arm_x, ky = v.arm_y, c = v.yaw_moment_coefficient;
  // Rotor 0 front-right, 1 front-left, 2 rear-left, 3 rear-right; 0 and 2 spin counter-clockwise
  // seen from above, so their drag torque on the body is clockwise: yaw gear -c; 1 and 3: +c.
  const std::array<std::array<double, 3>, 4> rotor = {{{kx, -ky, -c}, {kx, ky, c}, {-kx, ky, -c}, {-kx, -ky, c}}};
  x << "<mujoco model=\"fmpc_quadcopters\">\n"
    << "  <compiler angle=\"radian\" inertiafromgeom=\"false\" autolimits=\"false\"/>\n"
    << "  <option timestep=\"" << physics_dt << "\" gravity=\"0 0 " << -v.gravity
    << "\" integrator=\"" << (rk4 ? "RK4" : "Euler") << "\" density=\"0\" viscosity=\"0\">\n"
    << "    <flag contact=\"disable\"/>\n  </option>\n"
    // MuJoCo 2.2.2 sizes the stack at 10 MB per mjData by default; a contact-free vehicle uses a
    // few hundred bytes (maxuse_stack 54 mjtNum), and the swarm has one mjData per vehicle.
    << "  <size nstack=\"" << 20000 + 2000 * count << "\"/>\n"
    << "  <visual>\n    <global offwidth=\"1920\" offheight=\"1080\"/>\n"
    << "    <quality shadowsize=\"1024\" offsamples=\"0\"/>\n  </visual>\n"
    << "  <asset>\n    <texture name=\"grid\" type=\"2d\" builtin=\"checker\" rgb1=\".82 .83 .85\" "
       "rgb2=\".74 .75 .77\" width=\"512\" height=\"512\"/>\n"
    << "    <material name=\"floor\" texture=\"grid\" texrepeat=\"1 1\" texuniform=\"true\" reflectance=\"0\"/>\n"
    << "    <texture name=\"sky\" type=\"skybox\" builtin=\"gradient\" rgb1=\".9 .93 .97\" rgb2=\".55 .65 .8\" "
       "width=\"256\" height=\"256\"/>\n  </asset>\n"
    << "  <worldbody>\n"
    << "    <light name=\"sun\" directional=\"true\" pos=\"0 0 20\" dir=\"0.2 0.3 -1\" diffuse=\".8 .8 .8\" castshadow=\"false\"/>\n"
    << "    <geom name=\"floor\" type=\"plane\" size=\"0 0 0.05\" material=\"floor\" contype=\"0\" conaffinity=\"0\"/>\n";
  for (int i = 0; i < count; ++i) {
    const std::array<float, 4> colour = vehicle_colour(i);
    std::ostringstream rgba_text;
    rgba_text << colour[0] << ' ' << colour[1] << ' ' << colour[2] << ' ' << colour[3];
    const std::string rgba = rgba_text.str();
    x << "    <body name=\"quad" << i << "\" pos=\"" << 1.0 * i << " 0 1\">\n"
      << "      <freejoint name=\"quad" << i << "_joint\"/>\n"
      // Explicit principal inertia about the centre of mass: MuJoCo keeps these axes.
      << "      <inertial pos=\"0 0 0\" mass=\"" << v.mass << "\" diaginertia=\"" << v.inertia.x() << ' '
      << v.inertia.y() << ' ' << v.inertia.z() << "\"/>\n"
      << "      <geom name=\"quad" << i << "_hull\" type=\"box\" size=\"0.05 0.035 0.02\" rgba=\"" << rgba
      << "\" contype=\"0\" conaffinity=\"0\"/>\n"
      << "      <geom name=\"quad" << i << "_nose\" type=\"sphere\" pos=\"0.05 0 0\" size=\"0.015\" "
         "rgba=\"0.95 0.95 0.95 1\" contype=\"0\" conaffinity=\"0\"/>\n";
    for (int r = 0; r < 4; ++r) {
      const auto& p = rotor[static_cast<std::size_t>(r)];
      x << "      <geom type=\"capsule\" fromto=\"0 0 0 " << p[0] << ' ' << p[1]
        << " 0\" size=\"0.006\" rgba=\"0.2 0.2 0.2 1\" contype=\"0\" conaffinity=\"0\"/>\n"
        << "      <geom type=\"cylinder\" pos=\"" << p[0] << ' ' << p[1] << " 0.01\" size=\"0.065 0.003\" rgba=\""
        << (r < 2 ? "0.9 0.9 0.9 0.55" : "0.25 0.25 0.25 0.55") << "\" contype=\"0\" conaffinity=\"0\"/>\n"
        << "      <site name=\"quad" << i << "_rotor" << r << "\" pos=\"" << p[0] << ' ' << p[1] << " 0.01\"/>\n";
    }
    x << "    </body>\n";
  }
  x << "  </worldbody>\n  <actuator>\n";
  for (int i = 0; i < count; ++i)
    for (int r = 0; r < 4; ++r)
      x << "    <general name=\"quad" << i << "_rotor" << r << "\" site=\"quad" << i << "_rotor" << r
        << "\" gear=\"0 0 1 0 0 " << rotor[static_cast<std::size_t>(r)][2] << "\" dyntype=\"filter\" dynprm=\""
        << v.motor_time_constant << "\" gaintype=\"fixed\" gainprm=\"1\" biastype=\"none\" ctrllimited=\"true\" "
        << "ctrlrange=\"" << v.rotor_thrust_min << ' ' << v.rotor_thrust_max << "\"/>\n";
  x << "  </actuator>\n</mujoco>\n";
  return x.str();
}

MujocoModel::MujocoModel(const std::string& mjcf_text, int data_count) {
  install_error_handlers();
  mjVFS vfs;
  mj_defaultVFS(&vfs);
  const char* name = "fmpc_model.xml";
  const int size = static_cast<int>(mjcf_text.size());
  if (mj_makeEmptyFileVFS(&vfs, name, size) != 0) throw MujocoError("MuJoCo: could not create the virtual model file");
  const int index = mj_findFileVFS(&vfs, name);
  std::memcpy(vfs.filedata[index], mjcf_text.data(), mjcf_text.size());
  char error[1024] = {0};
  try {
    model_ = mj_loadXML(name, &vfs, error, sizeof(error));
  } catch (...) {
    mj_deleteVFS(&vfs);
    throw;
  }
  mj_deleteVFS(&vfs);
  if (model_ == nullptr) throw MujocoError(std::string("MuJoCo could not load the model: ") + error);
  try {
    for (int i = 0; i < data_count; ++i) {
      mjData* d = mj_makeData(model_);
      if (d == nullptr) throw MujocoError("MuJoCo: mj_makeData failed");
      data_.push_back(d);
      forward(i);
    }
  } catch (...) {
    release();
    throw;
  }
}

void MujocoModel::release() {
  for (mjData* d : data_) mj_deleteData(d);
  data_.clear();
  if (model_ != nullptr) mj_deleteModel(model_);
  model_ = nullptr;
}

MujocoModel::~MujocoModel() { release(); }

void MujocoModel::forward(int i) { mj_forward(model_, data(i)); }

}  // namespace fmpc::dyn
