#include "fmpc/dyn/renderer.hpp"

#include "fmpc/dyn/mujoco_error.hpp"

#include <EGL/egl.h>
#include <EGL/eglext.h>
#include <mujoco/mujoco.h>

#include <cstring>
#include <sstream>

namespace fmpc::dyn {

struct Renderer::Impl {
  EGLDisplay display = EGL_NO_DISPLAY;
  EGLContext context = EGL_NO_CONTEXT;
  mjvScene scene;
  mjvOption option;
  mjvCamera camera;
  mjrContext render_context;
  bool scene_made = false, context_made = false;
  std::vector<mjvGeom> extra;
};

namespace {

std::string egl_fail(const char* call) {
  std::ostringstream s;
  s << "headless rendering: " << call << " failed (EGL error 0x" << std::hex << eglGetError()
    << "); needs Mesa's EGL with EGL_MESA_platform_surfaceless (Debian: libegl-mesa0)";
  return s.str();
}

mjvGeom make_geom(int type, const Eigen::Vector3d& size, const Eigen::Vector3d& pos, const Rgba& rgba) {
  mjvGeom g;
  const mjtNum s[3] = {size.x(), size.y(), size.z()};
  const mjtNum p[3] = {pos.x(), pos.y(), pos.z()};
  mjv_initGeom(&g, type, s, p, nullptr, rgba.data());
  g.category = mjCAT_DECOR;
  return g;
}

}  // namespace

Renderer::Renderer(const RigidBodySwarm& swarm, int width, int height)
    : impl_(std::make_unique<Impl>()), swarm_(swarm), width_(width), height_(height) {
  install_error_handlers();
  if (width <= 0 || height <= 0 || width > 1920 || height > 1080)
    throw RenderError("headless rendering: image size " + std::to_string(width) + "x" + std::to_string(height) +
                      " must be within 1920x1080");
  auto get_platform_display =
      reinterpret_cast<PFNEGLGETPLATFORMDISPLAYEXTPROC>(eglGetProcAddress("eglGetPlatformDisplayEXT"));
  if (get_platform_display == nullptr) throw RenderError(egl_fail("eglGetProcAddress(eglGetPlatformDisplayEXT)"));
  Impl& r = *impl_;
  r.display = get_platform_display(EGL_PLATFORM_SURFACELESS_MESA, EGL_DEFAULT_DISPLAY, nullptr);
  if (r.display == EGL_NO_DISPLAY) throw RenderError(egl_fail("eglGetPlatformDisplayEXT(SURFACELESS_MESA)"));
  EGLint major = 0, minor = 0;
  if (eglInitialize(r.display, &major, &minor) != EGL_TRUE) throw RenderError(egl_fail("eglInitialize"));
  const EGLint attributes[] = {EGL_SURFACE_TYPE, EGL_PBUFFER_BIT, EGL_RED_SIZE, 8, EGL_GREEN_SIZE, 8, EGL_BLUE_SIZE, 8,
                               EGL_ALPHA_SIZE, 8, EGL_DEPTH_SIZE, 24, EGL_RENDERABLE_TYPE, EGL_OPENGL_BIT, EGL_NONE};
  EGLConfig config;
  EGLint configs = 0;
  if (eglChooseConfig(r.display, attributes, &config, 1, &configs) != EGL_TRUE || configs < 1)
    throw RenderError(egl_fail("eglChooseConfig"));
  if (eglBindAPI(EGL_OPENGL_API) != EGL_TRUE) throw RenderError(egl_fail("eglBindAPI(OpenGL)"));
  r.context = eglCreateContext(r.display, config, EGL_NO_CONTEXT, nullptr);
  if (r.context == EGL_NO_CONTEXT) throw RenderError(egl_fail("eglCreateContext"));
  if (eglMakeCurrent(r.display, EGL_NO_SURFACE, EGL_NO_SURFACE, r.context) != EGL_TRUE)
    throw RenderError(egl_fail("eglMakeCurrent"));
  const mjModel* m = swarm.mujoco().model();
  mjv_defaultScene(&r.scene);
  mjv_defaultOption(&r.option);
  mjv_defaultCamera(&r.camera);
  mjr_defaultContext(&r.render_context);
  mjv_makeScene(m, &r.scene, 2000);
  r.scene_made = true;
  mjr_makeContext(m, &r.render_context, mjFONTSCALE_150);
  r.context_made = true;
  mjr_setBuffer(mjFB_OFFSCREEN, &r.render_context);
  if (r.render_context.currentBuffer != mjFB_OFFSCREEN) throw RenderError("headless rendering: no offscreen buffer");
  rgb_.resize(static_cast<std::size_t>(width) * static_cast<std::size_t>(height) * 3);
  flipped_.resize(rgb_.size());
}

Renderer::~Renderer() {
  Impl& r = *impl_;
  if (r.context_made) mjr_freeContext(&r.render_context);
  if (r.scene_made) mjv_freeScene(&r.scene);
  if (r.display != EGL_NO_DISPLAY) {
    eglMakeCurrent(r.display, EGL_NO_SURFACE, EGL_NO_SURFACE, EGL_NO_CONTEXT);
    if (r.context != EGL_NO_CONTEXT) eglDestroyContext(r.display, r.context);
    eglTerminate(r.display);
  }
}

void Renderer::add_cylinder(const Eigen::Vector3d& c, double radius, double half_height, const Rgba& rgba) {
  impl_->extra.push_back(make_geom(mjGEOM_CYLINDER, {radius, half_height, 0.0}, c, rgba));  // model-style size
}
void Renderer::add_sphere(const Eigen::Vector3d& c, double radius, const Rgba& rgba) {
  impl_->extra.push_back(make_geom(mjGEOM_SPHERE, {radius, radius, radius}, c, rgba));
}
void Renderer::add_box(const Eigen::Vector3d& lo, const Eigen::Vector3d& hi, const Rgba& rgba) {
  impl_->extra.push_back(make_geom(mjGEOM_BOX, 0.5 * (hi - lo), 0.5 * (hi + lo), rgba));
}
void Renderer::add_line(const Eigen::Vector3d& a, const Eigen::Vector3d& b, double width, const Rgba& rgba) {
  mjvGeom g = make_geom(mjGEOM_CAPSULE, {width, width, width}, a, rgba);
  mjv_makeConnector(&g, mjGEOM_CAPSULE, width, a.x(), a.y(), a.z(), b.x(), b.y(), b.z());
  impl_->extra.push_back(g);
}

const std::vector<unsigned char>& Renderer::render() {
  Impl& r = *impl_;
  eglMakeCurrent(r.display, EGL_NO_SURFACE, EGL_NO_SURFACE, r.context);
  const mjModel* m = swarm_.mujoco().model();
  r.camera.type = mjCAMERA_FREE;
  for (int k = 0; k < 3; ++k) r.camera.lookat[k] = camera_.lookat[k];
  r.camera.distance = camera_.distance;
  r.camera.azimuth = camera_.azimuth;
  r.camera.elevation = camera_.elevation;
  // Vehicle 0 with the static world, then the moving geoms of every other vehicle's data,
  // recoloured so each vehicle keeps its own colour.
  mjv_updateScene(m, swarm_.mujoco().data(0), &r.option, nullptr, &r.camera, mjCAT_ALL, &r.scene);
  const int hull = mj_name2id(m, mjOBJ_GEOM, "quad0_hull");
  for (int i = 1; i < swarm_.mujoco().data_count(); ++i) {
    const int first = r.scene.ngeom;
    mjv_addGeoms(m, swarm_.mujoco().data(i), &r.option, nullptr, mjCAT_DYNAMIC, &r.scene);
    const Rgba c = vehicle_colour(i);
    for (int g = first; g < r.scene.ngeom; ++g)
      if (r.scene.geoms[g].objtype == mjOBJ_GEOM && r.scene.geoms[g].objid == hull)
        for (int k = 0; k < 4; ++k) r.scene.geoms[g].rgba[k] = c[static_cast<std::size_t>(k)];
  }
  for (const mjvGeom& g : r.extra) {
    if (r.scene.ngeom >= r.scene.maxgeom) break;
    r.scene.geoms[r.scene.ngeom++] = g;
  }
  r.extra.clear();
  const mjrRect viewport = {0, 0, width_, height_};
  mjr_render(viewport, &r.scene, &r.render_context);
  if (!label_.empty())
    mjr_overlay(mjFONT_NORMAL, mjGRID_TOPLEFT, viewport, label_.c_str(), nullptr, &r.render_context);
  mjr_readPixels(rgb_.data(), nullptr, viewport, &r.render_context);
  const std::size_t row = static_cast<std::size_t>(width_) * 3;
  for (int y = 0; y < height_; ++y)
    std::memcpy(flipped_.data() + static_cast<std::size_t>(y) * row,
                rgb_.data() + static_cast<std::size_t>(height_ - 1 - y) * row, row);
  return flipped_;
}

namespace {
std::FILE* open_ffmpeg(const std::string& args) {
  const std::string command = "ffmpeg -loglevel error -y " + args;
  std::FILE* p = popen(command.c_str(), "w");
  if (p == nullptr) throw RenderError("could not start ffmpeg: " + command);
  return p;
}
std::string quoted(const std::string& s) {
  std::string q = "'";
  for (char c : s) q += (c == '\'') ? std::string("'\\''") : std::string(1, c);
  return q + "'";
}
}  // namespace

void write_image(const std::string& path, const std::vector<unsigned char>& rgb, int width, int height) {
  std::ostringstream a;
  a << "-f rawvideo -pix_fmt rgb24 -s " << width << 'x' << height << " -i - -frames:v 1 " << quoted(path);
  std::FILE* p = open_ffmpeg(a.str());
  const std::size_t n = static_cast<std::size_t>(width) * static_cast<std::size_t>(height) * 3;
  const std::size_t written = std::fwrite(rgb.data(), 1, n, p);
  if (pclose(p) != 0 || written != n) throw RenderError("ffmpeg could not write " + path);
}

VideoWriter::VideoWriter(const std::string& path, int width, int height, double fps)
    : path_(path), frame_bytes_(static_cast<std::size_t>(width) * static_cast<std::size_t>(height) * 3) {
  std::ostringstream a;
  a << "-f rawvideo -pix_fmt rgb24 -s " << width << 'x' << height << " -r " << fps
    << " -i - -c:v libx264 -preset veryfast -crf 23 -pix_fmt yuv420p " << quoted(path);
  pipe_ = open_ffmpeg(a.str());
}

VideoWriter::~VideoWriter() {
  if (pipe_ != nullptr) pclose(pipe_);
}

void VideoWriter::write(const std::vector<unsigned char>& rgb) {
  if (pipe_ == nullptr || rgb.size() != frame_bytes_) throw RenderError("VideoWriter: bad frame for " + path_);
  if (std::fwrite(rgb.data(), 1, rgb.size(), pipe_) != rgb.size()) throw RenderError("ffmpeg stopped writing " + path_);
}

void VideoWriter::close() {
  if (pipe_ == nullptr) return;
  const int status = pclose(pipe_);
  pipe_ = nullptr;
  if (status != 0) throw RenderError("ffmpeg failed writing " + path_);
}

}  // namespace fmpc::dyn
