// fmpc run --render: replays a run into a visual-only RigidBodySwarm and renders it (dyn/).
#include <fmpc/sim/render.hpp>

#include <fmpc/dyn/renderer.hpp>
#include <fmpc/sim/mujoco_plant.hpp>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <stdexcept>

namespace fmpc::sim {
namespace {

dyn::Rgba with_alpha(std::array<float, 4> c, float a) { return {c[0], c[1], c[2], a}; }

struct Frame {
  Eigen::Matrix3Xd position;
  Eigen::Matrix4Xd attitude, thrust;
};

}  // namespace

bool rendering_available() { return true; }

std::vector<std::string> render_run(const std::string& dir, const Scenario& sc, const Trajectory& tr,
                                    const Plant& plant, const RenderOptions& opt) {
  const int n = sc.size();
  const int records = tr.records();
  if (n == 0 || records == 0) throw std::runtime_error("render: the run recorded nothing");
  const auto* rigid = dynamic_cast<const MujocoPlant*>(&plant);
  dyn::SwarmSettings vis_settings = sc.dynamics.model == "mujoco" ? mujoco_settings(sc) : dyn::SwarmSettings{};
  dyn::RigidBodySwarm vis(n, vis_settings);
  dyn::Renderer renderer(vis, opt.width, opt.height);  // throws dyn::RenderError (a runtime_error)

  // Frame the whole run: every recorded position and the obstacles near it.
  Eigen::Vector3d lo = Eigen::Vector3d::Constant(1e9), hi = Eigen::Vector3d::Constant(-1e9);
  for (const auto& x : tr.position) lo = lo.cwiseMin(x), hi = hi.cwiseMax(x);
  const Eigen::Vector3d centre = 0.5 * (lo + hi);
  const double extent = std::max((hi - lo).head<2>().norm(), 1.0);
  renderer.camera().lookat = Eigen::Vector3d(centre.x(), centre.y(), 0.5 * centre.z());
  renderer.camera().distance = 1.1 * extent + 2.0;
  renderer.camera().azimuth = -70.0;
  renderer.camera().elevation = -40.0;

  const auto& col = sc.controller.collision;
  const auto& con = sc.controller.connectivity;
  const double d_safe = col.safety_distance, e_max = con.max_distance;
  const bool planar = sc.planar(), links = con.constraints != ConstraintMode::kNone;
  const double top = std::max(hi.z() + 1.0, 2.5);

  const int record_every = records > 1 ? std::max(1, tr.step[1] - tr.step[0]) : 1;
  const int stride = std::max(1, static_cast<int>(std::lround(0.5 / sc.dt)) / record_every);

  auto frame_of = [&](int r) {
    Frame f;
    const int k = tr.step[static_cast<std::size_t>(r)];
    if (rigid != nullptr && k < rigid->records()) {
      rigid->recorded(k, f.position, f.attitude, f.thrust);
    } else {
      f.position.resize(3, n);
      for (int i = 0; i < n; ++i) f.position.col(i) = tr.x(r, i);
      f.attitude = Eigen::Matrix4Xd::Zero(4, n);
      f.attitude.row(0).setOnes();
      f.thrust = Eigen::Matrix4Xd::Constant(4, n, vis_settings.vehicle.hover_thrust());
    }
    return f;
  };

  auto draw = [&](int r) -> const std::vector<unsigned char>& {
    const Frame f = frame_of(r);
    vis.pose_for_rendering(f.position, f.attitude, f.thrust);
    for (const Obstacle& o : sc.obstacles) {
      const dyn::Rgba solid = {0.55f, 0.55f, 0.58f, 1.0f}, keep_out = {0.9f, 0.25f, 0.2f, 0.12f};
      if (o.type == Obstacle::Type::kCylinder) {
        const Eigen::Vector3d c(o.center.x(), o.center.y(), 0.5 * top);
        renderer.add_cylinder(c, std::max(o.radius, 0.01), 0.5 * top, solid);
        renderer.add_cylinder(c, o.radius + d_safe, 0.5 * top, keep_out);
      } else if (o.type == Obstacle::Type::kSphere) {
        renderer.add_sphere(o.center, std::max(o.radius, 0.01), solid);
        if (planar) {
          renderer.add_cylinder(Eigen::Vector3d(o.center.x(), o.center.y(), 0.5 * top), o.radius + d_safe, 0.5 * top, keep_out);
        } else {
          renderer.add_sphere(o.center, o.radius + d_safe, keep_out);
        }
      } else {
        renderer.add_box(o.min, o.max, solid);
        renderer.add_box(o.min - Eigen::Vector3d::Constant(d_safe), o.max + Eigen::Vector3d::Constant(d_safe), keep_out);
      }
    }
    double min_dist = 1e9, max_link = 0.0;
    for (int i = 0; i < n; ++i) {
      bool close = false;
      for (int j = 0; j < n; ++j) {
        if (j == i) continue;
        const double dij = plane_distance(f.position.col(i), f.position.col(j), planar);
        close = close || dij < d_safe;
        min_dist = std::min(min_dist, dij);
        if (links && j > i && (sc.adjacency(i, j) != 0 || sc.adjacency(j, i) != 0)) {
          max_link = std::max(max_link, dij);
          const dyn::Rgba c = dij <= e_max ? dyn::Rgba{0.1f, 0.65f, 0.2f, 0.7f} : dyn::Rgba{0.9f, 0.1f, 0.1f, 0.9f};
          renderer.add_line(f.position.col(i), f.position.col(j), 0.006, c);
        }
      }
      // Safety disc of radius D/2: two discs overlap exactly when the pair is closer than D.
      const Eigen::Vector3d p = f.position.col(i);
      renderer.add_cylinder(p - Eigen::Vector3d(0, 0, 0.03), 0.5 * d_safe, 0.004,
                            close ? dyn::Rgba{0.95f, 0.1f, 0.1f, 0.55f} : with_alpha(dyn::vehicle_colour(i), 0.25f));
      // Trail: the path so far, one segment per ~0.5 s.
      for (int q = stride; q <= r; q += stride)
        renderer.add_line(tr.x(q - stride, i), tr.x(q, i), 0.004, with_alpha(dyn::vehicle_colour(i), 0.8f));
    }
    char label[200];
    if (links)
      std::snprintf(label, sizeof label, "t = %.1f s   min distance %.2f m (D = %.2f)   longest link %.2f m (E = %.2f)",
                    tr.time[static_cast<std::size_t>(r)], min_dist, d_safe, max_link, e_max);
    else
      std::snprintf(label, sizeof label, "t = %.1f s   min distance %.2f m (D = %.2f)", tr.time[static_cast<std::size_t>(r)],
                    min_dist, d_safe);
    renderer.set_label(label);
    return renderer.render();
  };

  std::vector<std::string> written;
  if (opt.snapshots) {
    // Six instants, tiled 3 x 2 like the paper's Fig. 7.
    const int w = renderer.width(), h = renderer.height();
    std::vector<unsigned char> tile(static_cast<std::size_t>(3 * w) * static_cast<std::size_t>(2 * h) * 3, 255);
    // Spread over the manoeuvre: up to 1 s after the last record where anyone moves > 5 cm/s.
    int last = 0;
    for (int r = 1; r < records; ++r)
      for (int i = 0; i < n; ++i) {
        const double dt = tr.time[static_cast<std::size_t>(r)] - tr.time[static_cast<std::size_t>(r - 1)];
        if (dt > 0 && (tr.x(r, i) - tr.x(r - 1, i)).norm() / dt > 0.05) last = r;
      }
    const int end = std::min(records - 1, last + static_cast<int>(std::lround(1.0 / (sc.dt * record_every))));
    for (int s = 0; s < 6; ++s) {
      const int r = static_cast<int>(std::lround(s * std::max(end, 5) / 5.0)) > records - 1
                        ? records - 1
                        : static_cast<int>(std::lround(s * std::max(end, 5) / 5.0));
      const std::vector<unsigned char>& img = draw(r);
      const int ox = (s % 3) * w, oy = (s / 3) * h;
      for (int y = 0; y < h; ++y)
        std::copy_n(img.begin() + static_cast<std::ptrdiff_t>(y) * w * 3, static_cast<std::size_t>(w) * 3,
                    tile.begin() + (static_cast<std::ptrdiff_t>(oy + y) * 3 * w + ox) * 3);
    }
    dyn::write_image(dir + "/snapshots.png", tile, 3 * w, 2 * h);
    written.push_back(dir + "/snapshots.png");
  }
  if (opt.video) {
    const int every = std::max(1, opt.video_every);
    const double step_time = records > 1 ? tr.time[1] - tr.time[0] : sc.dt;
    dyn::VideoWriter video(dir + "/video.mp4", renderer.width(), renderer.height(), 1.0 / (step_time * every));
    for (int r = 0; r < records; r += every) video.write(draw(r));
    video.close();
    written.push_back(dir + "/video.mp4");
  }
  return written;
}

}  // namespace fmpc::sim
