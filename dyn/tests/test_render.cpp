// Headless rendering: a frame of the swarm plus decorations, checked by pixel colour at known
// places (a red sphere filling the image centre; a vehicle's colour somewhere in the frame).
#include "fmpc/dyn/renderer.hpp"

#include <gtest/gtest.h>

#include <cstdio>

namespace fmpc::dyn {
namespace {

TEST(DynRender, SurfacelessEglFrameShowsDecorationsAndVehicles) {
  RigidBodySwarm swarm(2, SwarmSettings{});
  Eigen::Matrix3Xd p(3, 2);
  p << 0.0, 0.6, 0.0, 0.0, 1.0, 1.0;
  swarm.reset(p);
  std::unique_ptr<Renderer> r;
  try {
    r = std::make_unique<Renderer>(swarm, 320, 240);
  } catch (const RenderError& e) {
    GTEST_SKIP() << e.what();
  }
  r->camera().lookat = {0.3, 0.0, 1.0};
  r->camera().distance = 2.0;
  r->camera().elevation = -30;
  const std::vector<unsigned char>& plain = r->render();
  ASSERT_EQ(plain.size(), 320u * 240u * 3u);
  // Vehicle 0's hull colour (0.12 0.47 0.71, shaded) appears: a bluish pixel exists.
  int blue = 0;
  for (std::size_t i = 0; i < plain.size(); i += 3)
    if (plain[i + 2] > plain[i] + 60 && plain[i + 2] > plain[i + 1] + 20) ++blue;
  EXPECT_GT(blue, 20);
  // A red sphere between the camera and the look-at point covers the centre pixel.
  r->add_sphere({0.3, 0.0, 1.0}, 0.3, {1.0f, 0.0f, 0.0f, 1.0f});
  const std::vector<unsigned char>& red = r->render();
  const std::size_t c = (120u * 320u + 160u) * 3u;
  std::printf("centre pixel %d %d %d\n", red[c], red[c + 1], red[c + 2]);
  EXPECT_GT(red[c], 120);
  EXPECT_LT(red[c + 1], 60);
  EXPECT_LT(red[c + 2], 60);
}

}  // namespace
}  // namespace fmpc::dyn
