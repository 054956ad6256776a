// Pinocchio side of `scripts/bench-vs-pinocchio.sh`: times the calls that hfmc's criterion
// benchmarks (benches/dynamics.rs) time, on the same URDFs and the same fixed-seed states.
//
//   bench <robots-dir> <paper_arm.urdf> [measure-seconds-per-call]
//
// prints one line `<benchmark id> <median ns per call> <min ns> <max ns>` per call, with the
// ids of hfmc's criterion benchmarks (`rnea/ur5`, ...). Each figure is the median over
// samples of batches timed with steady_clock (a batch lasts ~1 ms), after a warm-up.
// Pinocchio marks this constraintDynamics signature as one whose API will change
#pragma GCC diagnostic ignored "-Wdeprecated-declarations"
#include <pinocchio/algorithm/aba.hpp>
#include <pinocchio/algorithm/constrained-dynamics.hpp>
#include <pinocchio/algorithm/crba.hpp>
#include <pinocchio/algorithm/frames.hpp>
#include <pinocchio/algorithm/jacobian.hpp>
#include <pinocchio/algorithm/kinematics.hpp>
#include <pinocchio/algorithm/rnea.hpp>
#include <pinocchio/multibody.hpp>

#include "setup.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <vector>

namespace pin = pinocchio;

// Keeps the compiler from dropping or hoisting the timed call (as criterion's black_box).
template<typename T>
inline void escape(T const & x)
{
  asm volatile("" : : "r"(&x) : "memory");
}

// The LCG of benches/common/mod.rs::state: the same q, v, a for the same n and seed.
static void state(int n, uint64_t seed, Eigen::VectorXd & q, Eigen::VectorXd & v, Eigen::VectorXd & a)
{
  uint64_t s = seed * 6364136223846793005ULL + 1442695040888963407ULL;
  auto next = [&s]() {
    s = s * 6364136223846793005ULL + 1442695040888963407ULL;
    return (double)(s >> 11) / (double)(1ULL << 53) * 2.0 - 1.0;
  };
  q.resize(n);
  v.resize(n);
  a.resize(n);
  for (int i = 0; i < n; ++i)
    q[i] = 3.0 * next();
  for (int i = 0; i < n; ++i)
    v[i] = 2.0 * next();
  for (int i = 0; i < n; ++i)
    a[i] = 2.0 * next();
}

// hfmc's coordinates are joint angles; Pinocchio's configuration of a continuous (unbounded
// revolute) joint, as the paper arm's, is (cos q, sin q): nq = 2, nv = 1.
static Eigen::VectorXd pin_configuration(const pin::Model & model, const Eigen::VectorXd & angles)
{
  Eigen::VectorXd q(model.nq);
  for (pin::JointIndex j = 1; j < (pin::JointIndex)model.njoints; ++j)
  {
    const int iq = model.idx_qs[j], iv = model.idx_vs[j];
    if (model.nqs[j] == 2 && model.nvs[j] == 1)
    {
      q[iq] = std::cos(angles[iv]);
      q[iq + 1] = std::sin(angles[iv]);
    }
    else
      q[iq] = angles[iv];
  }
  return q;
}

static double g_measure = 1.0;

template<typename F>
static void time_call(const std::string & id, F && f)
{
  using clk = std::chrono::steady_clock;
  // calibrate a batch of ~1 ms
  long iters = 1;
  for (;;)
  {
    auto t0 = clk::now();
    for (long i = 0; i < iters; ++i)
      f();
    double dt = std::chrono::duration<double>(clk::now() - t0).count();
    if (dt > 1e-3)
      break;
    iters *= 2;
  }
  // warm-up
  auto w0 = clk::now();
  while (std::chrono::duration<double>(clk::now() - w0).count() < 0.2 * g_measure)
    for (long i = 0; i < iters; ++i)
      f();
  std::vector<double> ns;
  auto m0 = clk::now();
  while (std::chrono::duration<double>(clk::now() - m0).count() < g_measure || ns.size() < 11)
  {
    auto t0 = clk::now();
    for (long i = 0; i < iters; ++i)
      f();
    ns.push_back(std::chrono::duration<double, std::nano>(clk::now() - t0).count() / iters);
  }
  std::sort(ns.begin(), ns.end());
  std::printf("%s %.2f %.2f %.2f\n", id.c_str(), ns[ns.size() / 2], ns.front(), ns.back());
  std::fflush(stdout);
}

static void bench_robot(const std::string & name, const std::string & urdf, const std::string & tool)
{
  pin::Model model;
  load_urdf(urdf, model);
  pin::Data data(model);
  const int n = model.nv;
  Eigen::VectorXd angles, v, a;
  state(n, 42, angles, v, a);
  const Eigen::VectorXd q = pin_configuration(model, angles);
  const pin::FrameIndex fid = model.getFrameId(tool);
  if (fid >= (pin::FrameIndex)model.nframes)
  {
    std::fprintf(stderr, "%s: no frame %s\n", name.c_str(), tool.c_str());
    std::exit(1);
  }
  const Eigen::VectorXd zero = Eigen::VectorXd::Zero(n);
  pin::Data::Matrix6x J = pin::Data::Matrix6x::Zero(6, n);
  // The wheel's libpinocchio_default holds the algorithms precompiled for these argument
  // types (its `extern template` declarations): Eigen::Ref<const VectorXd> for rnea, crba,
  // aba, coriolis and forwardKinematics, VectorXd / Matrix6x for the frame Jacobian and
  // constraintDynamics. Calling with exactly those types links to them instead of compiling
  // the algorithms again from the headers (which is what made the harness take > 40 min to
  // build here).
  using CRef = Eigen::Ref<const Eigen::VectorXd>;
  const CRef qr(q), vr(v), ar(a), zr(zero);

  time_call("rnea/" + name, [&] {
    escape(q);
    escape(pin::rnea(model, data, qr, vr, ar));
  });
  time_call("crba/" + name, [&] {
    escape(q);
    // Pinocchio's default (LOCAL) crba fills the upper triangle; hfmc's both
    escape(pin::crba(model, data, qr, pin::Convention::LOCAL));
  });
  time_call("coriolis/" + name, [&] {
    escape(q);
    escape(pin::computeCoriolisMatrix(model, data, qr, vr));
  });
  time_call("jacobian/" + name, [&] {
    escape(q);
    pin::computeFrameJacobian(model, data, q, fid, pin::LOCAL, J);
    escape(J);
  });
  time_call("jdot_qdot/" + name, [&] {
    escape(q);
    pin::forwardKinematics(model, data, qr, vr, zr);
    auto acc = pin::getFrameAcceleration(model, data, fid, pin::LOCAL);
    escape(acc);
  });
  time_call("forward_dynamics/" + name, [&] {
    escape(q);
    escape(pin::aba(model, data, qr, vr, ar, pin::Convention::LOCAL));
  });

  // constrained forward dynamics: a 3D point contact at the tool frame (m = 3, as hfmc's
  // disc-on-sphere contact of the constrained_fd bench)
  const pin::Frame & frame = model.frames[fid];
  std::vector<pin::RigidConstraintModel> contacts;
  contacts.push_back(pin::RigidConstraintModel(
    pin::CONTACT_3D, model, frame.parentJoint, frame.placement, pin::LOCAL));
  std::vector<pin::RigidConstraintData> contact_datas;
  contact_datas.push_back(pin::RigidConstraintData(contacts[0]));
  pin::initConstraintDynamics(model, data, contacts, contact_datas);
  pin::ProximalSettings settings; // Pinocchio's defaults: mu = 0, one iteration
  time_call("constrained_fd/" + name, [&] {
    escape(q);
    escape(pin::constraintDynamics(model, data, q, v, a, contacts, contact_datas, settings));
  });
}

int main(int argc, char ** argv)
{
  if (argc < 3)
  {
    std::fprintf(stderr, "usage: %s <example-robot-data robots dir> <paper_arm.urdf> [seconds]\n", argv[0]);
    return 2;
  }
  const std::string robots = argv[1];
  if (argc > 3)
    g_measure = std::atof(argv[3]);
  bench_robot("paper_arm", argv[2], "ee");
  bench_robot("ur5", robots + "/ur_description/urdf/ur5_robot.urdf", "tool0");
  bench_robot("panda", robots + "/panda_description/urdf/panda.urdf", "panda_hand_tcp");
  return 0;
}
