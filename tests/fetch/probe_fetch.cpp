// Developer probe (not a test): prints a scripted Reach/Push episode.
#include <cstdio>
#include "fetch_plugin.hpp"
int main(int argc, char **argv) {
  using namespace fetch_test;
  const std::string id = argc > 1 ? argv[1] : "FetchReach";
  Env env(id);
  env.reset(1);
  auto g = env.grip();
  std::printf("start grip %.4f %.4f %.4f goal %.4f %.4f %.4f\n", g[0], g[1], g[2], env.desired()[0], env.desired()[1], env.desired()[2]);
  std::array<float, 3> tgt{env.desired()[0], env.desired()[1], env.desired()[2]};
  for (int t = 0; t < 50; ++t) {
    auto r = env.step(towards(env.grip(), tgt, -1));
    g = env.grip();
    std::printf("t=%2d grip %.4f %.4f %.4f  d=%.4f r=%.0f s=%d obj %.4f %.4f %.4f\n", t, g[0], g[1], g[2], env.goal_distance(), r.reward, r.success,
                env.achieved()[0], env.achieved()[1], env.achieved()[2]);
  }
}
