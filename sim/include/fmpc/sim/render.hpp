// `fmpc run --render`: headless pictures of a run, rendered with MuJoCo (dyn/) through an EGL
// surfaceless context: snapshots like the paper's Fig. 7 and an MP4 video (ffmpeg), with the
// obstacles, each quadcopter's safety disc (radius D/2: two discs overlap when closer than D),
// the obstacles' keep-out zone (radius + D) and the communication links (green within E, red
// beyond). Works for kinematic runs too (vehicles drawn level). Owned by the dyn developer.
#pragma once

#include <fmpc/sim/plant.hpp>
#include <fmpc/sim/scenario.hpp>
#include <fmpc/sim/trajectory.hpp>

#include <string>
#include <vector>

namespace fmpc::sim {

struct RenderOptions {
  bool video = true;        //!< DIR/video.mp4, one frame per recorded step at 1/dt frames per second
  bool snapshots = true;    //!< DIR/snapshots.png: 6 instants tiled 3 x 2 (and snapshot_K.png each)
  int width = 960;          //!< video frame [px]
  int height = 540;         //!< [px]
  int video_every = 1;      //!< render every this many records
};

//! Whether this build can render (MuJoCo present); the EGL context is only tried by render_run.
bool rendering_available();

//! Renders the run into dir; returns the files written. Throws std::runtime_error with the
//! reason when rendering cannot work (no MuJoCo in the build, no EGL, ffmpeg failing).
std::vector<std::string> render_run(const std::string& dir, const Scenario& scenario, const Trajectory& trajectory,
                                    const Plant& plant, const RenderOptions& options = {});

}  // namespace fmpc::sim
