// Times Pinocchio's C++ algorithms on one URDF with a free-flyer root, for evals/bench_dynamics.py.
// Usage: bench <urdf> <link> <px> <py> <pz> <repeats>
// Prints one JSON object: nanoseconds per call ({"median", "min"} over repeats) for each algorithm, on the
// same calls geta's criterion bench (env-core/benches/dynamics.rs) makes.
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <functional>
#include <random>
#include <string>
#include <vector>

#include <pinocchio/algorithm/aba.hpp>
#include <pinocchio/algorithm/center-of-mass.hpp>
#include <pinocchio/algorithm/centroidal.hpp>
#include <pinocchio/algorithm/crba.hpp>
#include <pinocchio/algorithm/frames.hpp>
#include <pinocchio/algorithm/jacobian.hpp>
#include <pinocchio/algorithm/kinematics.hpp>
#include <pinocchio/algorithm/rnea.hpp>
#include <pinocchio/multibody.hpp>
#include <pinocchio/parsers/urdf.hpp>

namespace pin = pinocchio;

int main(int argc, char** argv) {
  if (argc != 7) {
    std::fprintf(stderr, "usage: %s urdf link px py pz repeats\n", argv[0]);
    return 2;
  }
  pin::Model model;
  pin::urdf::buildModel(argv[1], pin::JointModelFreeFlyer(), model);
  const auto link = model.getFrameId(argv[2]);
  const pin::Frame& f = model.frames[link];
  pin::SE3 offset(Eigen::Matrix3d::Identity(), Eigen::Vector3d(std::atof(argv[3]), std::atof(argv[4]), std::atof(argv[5])));
  const auto frame = model.addFrame(pin::Frame("bench_point", f.parentJoint, f.placement * offset, pin::OP_FRAME));
  const int repeats = std::atoi(argv[6]);
  pin::Data data(model);

  // Random states as in the Rust bench: base in [-1, 1]^3, uniform quaternion, joints in [-1.5, 1.5].
  const int n_states = 64;
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  std::normal_distribution<double> g(0.0, 1.0);
  std::vector<Eigen::VectorXd> qs, vs, as;
  for (int s = 0; s < n_states; ++s) {
    Eigen::VectorXd q(model.nq), v(model.nv), a(model.nv);
    q.head<3>() << u(rng), u(rng), u(rng);
    Eigen::Vector4d quat(g(rng), g(rng), g(rng), g(rng));
    q.segment<4>(3) = quat.normalized();
    for (pin::JointIndex j = 2; j < (pin::JointIndex)model.njoints; ++j) {
      const int iq = model.idx_qs[j];
      const double x = 1.5 * u(rng);
      if (model.nqs[j] == 2) {
        q[iq] = std::cos(x);
        q[iq + 1] = std::sin(x);
      } else {
        q[iq] = x;
      }
    }
    for (int k = 0; k < model.nv; ++k) {
      v[k] = 2.0 * u(rng);
      a[k] = 3.0 * u(rng);
    }
    qs.push_back(q);
    vs.push_back(v);
    as.push_back(a);
  }
  std::vector<Eigen::VectorXd> taus;
  for (int s = 0; s < n_states; ++s) taus.push_back(pin::rnea(model, data, qs[s], vs[s], as[s]));
  pin::Data::Matrix6x J(6, model.nv);
  J.setZero();

  double sink = 0.0;
  // Per-call time of `repeats` batches of about 1 ms each, as the criterion bench samples (flat
  // sampling, 1 ms per sample): the median, and the minimum (the batch least disturbed by other
  // processes, the robust figure on a loaded machine). Batches this short mostly fit in one
  // scheduler slice, so on a loaded machine both sides lose time to other processes alike.
  auto time = [&](const std::function<void(int)>& call) {
    std::vector<double> per_call;
    // Warm-up of 20 ms, which also sizes the batches.
    int calls = 0;
    const auto w0 = std::chrono::steady_clock::now();
    while (std::chrono::steady_clock::now() - w0 < std::chrono::milliseconds(20)) call(calls++ % n_states);
    const double warm_ns = std::chrono::duration<double, std::nano>(std::chrono::steady_clock::now() - w0).count();
    const int inner = std::max(1, (int)(1e6 * calls / warm_ns));
    for (int r = 0; r < repeats; ++r) {
      auto t0 = std::chrono::steady_clock::now();
      for (int k = 0; k < inner; ++k) call(k % n_states);
      auto t1 = std::chrono::steady_clock::now();
      per_call.push_back(std::chrono::duration<double, std::nano>(t1 - t0).count() / inner);
    }
    std::sort(per_call.begin(), per_call.end());
    char buf[96];
    std::snprintf(buf, sizeof buf, "{\"median\": %.3f, \"min\": %.3f}", per_call[per_call.size() / 2], per_call[0]);
    return std::string(buf);
  };
  const Eigen::VectorXd zero = Eigen::VectorXd::Zero(model.nv);
  std::printf("{");
  std::printf("\"rnea\": %s", time([&](int s) { sink += pin::rnea(model, data, qs[s], vs[s], as[s])[0]; }).c_str());
  std::printf(", \"nonlinear_effects\": %s",
              time([&](int s) { sink += pin::nonLinearEffects(model, data, qs[s], vs[s])[0]; }).c_str());
  std::printf(", \"crba\": %s", time([&](int s) { sink += pin::crba(model, data, qs[s])(0, 0); }).c_str());
  std::printf(", \"aba\": %s", time([&](int s) { sink += pin::aba(model, data, qs[s], vs[s], taus[s])[0]; }).c_str());
  std::printf(", \"jacobian\": %s", time([&](int s) {
                pin::computeFrameJacobian(model, data, qs[s], frame, pin::LOCAL_WORLD_ALIGNED, J);
                sink += J(0, 0);
              }).c_str());
  std::printf(", \"jdot_qdot\": %s", time([&](int s) {
                pin::forwardKinematics(model, data, qs[s], vs[s], zero);
                sink += pin::getFrameClassicalAcceleration(model, data, frame, pin::LOCAL_WORLD_ALIGNED).linear()[0];
              }).c_str());
  std::printf(", \"com\": %s", time([&](int s) { sink += pin::centerOfMass(model, data, qs[s])[0]; }).c_str());
  std::printf(", \"com_jacobian\": %s",
              time([&](int s) { sink += pin::jacobianCenterOfMass(model, data, qs[s])(0, 0); }).c_str());
  std::printf(", \"centroidal_momentum_matrix\": %s",
              time([&](int s) { sink += pin::computeCentroidalMap(model, data, qs[s])(0, 0); }).c_str());
  std::printf(", \"sink\": %g}\n", sink);
  return 0;
}
