// Peer timing for `cargo bench -p model --bench dynamics`: Pinocchio's C++ (the pin 4.1.0
// wheel's headers and libpinocchio_default) on the same URDF and the same protocol — a pool of
// 16 random states, each algorithm called in a warm loop, best of 7 repetitions.
// Prints one JSON object: nanoseconds per call.
#include <pinocchio/algorithm/centroidal.hpp>
#include <pinocchio/algorithm/crba.hpp>
#include <pinocchio/algorithm/frames.hpp>
#include <pinocchio/algorithm/jacobian.hpp>
#include <pinocchio/algorithm/joint-configuration.hpp>
#include <pinocchio/algorithm/rnea.hpp>
#include <pinocchio/serialization.hpp>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <vector>

namespace pin = pinocchio;

template <typename F> double best_ns(int iters, F f) {
  double best = 1e300;
  for (int rep = 0; rep < 7; ++rep) {
    auto t0 = std::chrono::steady_clock::now();
    for (int i = 0; i < iters; ++i) f(i);
    auto t1 = std::chrono::steady_clock::now();
    best = std::min(best, std::chrono::duration<double, std::nano>(t1 - t0).count() / iters);
  }
  return best;
}

int main(int argc, char **argv) {
  if (argc < 3) {
    std::fprintf(stderr, "usage: pin_timing MODEL.bin ITERS\n");
    return 2;
  }
  const int iters = std::atoi(argv[2]);
  pin::Model model;
  model.loadFromBinary(argv[1]);  // written by pin.Model.saveToBinary from our URDF + free-flyer
  model.lowerPositionLimit.head<3>().fill(-1.0);
  model.upperPositionLimit.head<3>().fill(1.0);
  pin::Data data(model);
  std::vector<Eigen::VectorXd> qs, vs, as;
  for (int i = 0; i < 16; ++i) {
    qs.push_back(pin::randomConfiguration(model));
    vs.push_back(Eigen::VectorXd::Random(model.nv));
    as.push_back(Eigen::VectorXd::Random(model.nv));
  }
  std::vector<pin::FrameIndex> bodies;
  for (pin::FrameIndex f = 0; f < model.frames.size(); ++f)
    if (model.frames[f].type == pin::BODY) bodies.push_back(f);
  pin::Data::Matrix6x J(6, model.nv);
  double sink = 0;
  double t_crba = best_ns(iters, [&](int i) { sink += pin::crba(model, data, qs[i & 15])(0, 0); });
  double t_rnea = best_ns(iters, [&](int i) { sink += pin::rnea(model, data, qs[i & 15], vs[i & 15], as[i & 15])[0]; });
  double t_jac = best_ns(iters, [&](int i) {
    pin::computeJointJacobians(model, data, qs[i & 15]);
    pin::updateFramePlacements(model, data);
    for (auto f : bodies) {
      J.setZero();
      pin::getFrameJacobian(model, data, f, pin::LOCAL_WORLD_ALIGNED, J);
      sink += J(0, 0);
    }
  });
  double t_ccrba = best_ns(iters, [&](int i) { sink += pin::ccrba(model, data, qs[i & 15], vs[i & 15])(0, 0); });
  std::printf("{\"nv\": %d, \"frames\": %zu, \"crba_ns\": %.1f, \"rnea_ns\": %.1f, \"frame_jacobians_ns\": %.1f, "
              "\"ccrba_ns\": %.1f, \"sink\": %g}\n",
              model.nv, bodies.size(), t_crba, t_rnea, t_jac, t_ccrba, sink != 0 ? 1.0 : 0.0);
  return 0;
}
