// Headless rendering of a RigidBodySwarm: an EGL surfaceless (Mesa) OpenGL context, MuJoCo's
// offscreen buffer, decorations added per frame (obstacles, safety discs, links), and image /
// video output through ffmpeg. Not for the control loop: it allocates and may throw.
#pragma once

#include "fmpc/dyn/rigid_body_swarm.hpp"

#include <Eigen/Core>
#include <array>
#include <cstdio>
#include <memory>
#include <stdexcept>
#include <string>
#include <vector>

namespace fmpc::dyn {

class RenderError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

using Rgba = std::array<float, 4>;

struct Camera {
  Eigen::Vector3d lookat{0.0, 0.0, 1.0};  //!< [m]
  double distance = 6.0;                  //!< [m]
  double azimuth = 90.0;                  //!< [deg]
  double elevation = -45.0;               //!< [deg]
};

class Renderer {
 public:
  //! Throws RenderError when no EGL/OpenGL context can be made (message says which call failed).
  Renderer(const RigidBodySwarm& swarm, int width, int height);
  ~Renderer();
  Renderer(const Renderer&) = delete;
  Renderer& operator=(const Renderer&) = delete;

  int width() const { return width_; }
  int height() const { return height_; }
  Camera& camera() { return camera_; }

  // Decorations drawn on top of the model in the next render() (cleared after it).
  void add_cylinder(const Eigen::Vector3d& center, double radius, double half_height, const Rgba& rgba);
  void add_sphere(const Eigen::Vector3d& center, double radius, const Rgba& rgba);
  void add_box(const Eigen::Vector3d& min, const Eigen::Vector3d& max, const Rgba& rgba);
  void add_line(const Eigen::Vector3d& a, const Eigen::Vector3d& b, double width, const Rgba& rgba);
  void set_label(const std::string& text) { label_ = text; }

  //! Renders the swarm's current state; returns RGB rows, top row first (width x height x 3).
  const std::vector<unsigned char>& render();

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
  const RigidBodySwarm& swarm_;
  int width_, height_;
  Camera camera_;
  std::string label_;
  std::vector<unsigned char> rgb_, flipped_;
};

//! Writes one RGB image (top row first) to a PNG (or any format ffmpeg infers from the name).
void write_image(const std::string& path, const std::vector<unsigned char>& rgb, int width, int height);

//! Streams RGB frames to ffmpeg (H.264 MP4). close() waits for ffmpeg and throws on failure.
class VideoWriter {
 public:
  VideoWriter(const std::string& path, int width, int height, double fps);
  ~VideoWriter();
  VideoWriter(const VideoWriter&) = delete;
  VideoWriter& operator=(const VideoWriter&) = delete;
  void write(const std::vector<unsigned char>& rgb);
  void close();

 private:
  std::FILE* pipe_ = nullptr;
  std::string path_;
  std::size_t frame_bytes_;
};

}  // namespace fmpc::dyn
