// TSID peer of `cargo bench -p ctrl --bench tick`: the same task set as our WBC formulated with
// TSID (C++ libtsid, eiquadprog-fast HQP) on our DRACO 3 URDF — CoM, torso orientation,
// upper-body posture, 6-D contacts on both feet (single support: right foot as a swing SE3
// task) — timed per tick (computeProblemData + solve + actuator forces) with the same state
// perturbation as ours over TICKS ticks after 200 warm-up ticks. The `_limited` cases add TSID's
// actuation-bounds task (torque bounds at 80 % of the largest actuator torque of the nominal
// state, as ours) and its joint-bounds task (velocity and acceleration bounds) as constraints.
// argv: MODEL.bin (Pinocchio model with free-flyer, serialized) TICKS. Prints JSON.
#include <pinocchio/algorithm/joint-configuration.hpp>
#include <pinocchio/serialization/model.hpp>
#include <tsid/contacts/contact-6d.hpp>
#include <tsid/formulations/inverse-dynamics-formulation-acc-force.hpp>
#include <tsid/robots/robot-wrapper.hpp>
#include <tsid/solvers/solver-HQP-factory.hxx>
#include <tsid/tasks/task-actuation-bounds.hpp>
#include <tsid/tasks/task-joint-bounds.hpp>
#include <tsid/tasks/task-com-equality.hpp>
#include <tsid/tasks/task-joint-posture.hpp>
#include <tsid/tasks/task-se3-equality.hpp>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <memory>
#include <vector>

using namespace tsid;
using Eigen::VectorXd;

static double pct(std::vector<double> v, double p) {
  std::sort(v.begin(), v.end());
  return v[(size_t)std::lround((v.size() - 1) * p)];
}

int main(int argc, char **argv) {
  if (argc < 3) return 2;
  const int ticks = std::atoi(argv[2]);
  pinocchio::Model pm;
  pm.loadFromBinary(argv[1]);
  robots::RobotWrapper robot(pm, robots::RobotWrapper::FLOATING_BASE_SYSTEM, false);
  const auto &model = robot.model();
  VectorXd q = pinocchio::neutral(model);
  q[2] = 0.75;
  const std::vector<std::pair<const char *, double>> nominal = {
      {"l_shoulder_aa", 0.523}, {"r_shoulder_aa", -0.523}, {"l_elbow_fe", -1.57}, {"r_elbow_fe", -1.57},
      {"l_hip_fe", -0.785},     {"r_hip_fe", -0.785},      {"l_knee_fe_jp", 0.785}, {"r_knee_fe_jp", 0.785},
      {"l_knee_fe_jd", 0.785},  {"r_knee_fe_jd", 0.785},   {"l_ankle_fe", -0.785},  {"r_ankle_fe", -0.785}};
  for (auto &n : nominal) q[model.joints[model.getJointId(n.first)].idx_q()] = n.second;
  const char *upper[] = {"neck_pitch", "l_shoulder_fe", "l_shoulder_aa", "l_shoulder_ie", "l_elbow_fe",
                         "l_wrist_ps", "l_wrist_pitch", "r_shoulder_fe", "r_shoulder_aa", "r_shoulder_ie",
                         "r_elbow_fe", "r_wrist_ps", "r_wrist_pitch"};
  const int nv = model.nv;
  std::printf("{");
  double worst_ratio[2] = {0, 0};
  const int cases[4][2] = {{0, 0}, {1, 0}, {0, 1}, {1, 1}};
  for (int c_i = 0; c_i < 4; ++c_i) {
    const int single = cases[c_i][0], limited = cases[c_i][1];
    InverseDynamicsFormulationAccForce form("tsid", robot, false);
    VectorXd v = VectorXd::Zero(nv);
    form.computeProblemData(0.0, q, v);
    const auto &data = form.data();
    Eigen::Matrix<double, 3, 4> pts;
    const double lx = 0.09, ly = 0.04;
    pts << lx, lx, -lx, -lx, ly, -ly, ly, -ly, 0, 0, 0, 0;
    std::vector<std::shared_ptr<contacts::Contact6d>> cs;
    std::vector<std::string> feet = {"l_foot_contact", "r_foot_contact"};
    for (int k = 0; k < (single ? 1 : 2); ++k) {
      auto c = std::make_shared<contacts::Contact6d>("c" + feet[k], robot, feet[k], pts, Eigen::Vector3d(0, 0, 1),
                                                     0.5, 1.0, 1000.0);
      c->Kp(300 * VectorXd::Ones(6));
      c->Kd(30 * VectorXd::Ones(6));
      c->setReference(robot.framePosition(data, model.getFrameId(feet[k])));
      form.addRigidContact(*c, 1e-5);
      cs.push_back(c);
    }
    tasks::TaskComEquality com("com", robot);
    com.Kp(100 * VectorXd::Ones(3));
    com.Kd(20 * VectorXd::Ones(3));
    form.addMotionTask(com, 1000.0, 1, 0.0);
    trajectories::TrajectorySample sc(3);
    sc.setValue(robot.com(data));
    com.setReference(sc);
    tasks::TaskSE3Equality torso("torso", robot, "torso_com_link");
    torso.Kp(100 * VectorXd::Ones(6));
    torso.Kd(10 * VectorXd::Ones(6));
    VectorXd m6(6);
    m6 << 0, 0, 0, 1, 1, 1;
    torso.setMask(m6);
    form.addMotionTask(torso, 100.0, 1, 0.0);
    torso.setReference(pinocchio::SE3::Identity());
    tasks::TaskJointPosture post("posture", robot);
    VectorXd mask = VectorXd::Zero(nv - 6);
    for (auto n : upper) mask[model.joints[model.getJointId(n)].idx_v() - 6] = 1;
    post.setMask(mask);
    post.Kp(100 * VectorXd::Ones(nv - 6));
    post.Kd(10 * VectorXd::Ones(nv - 6));
    form.addMotionTask(post, 10.0, 1, 0.0);
    trajectories::TrajectorySample sp(nv - 6);
    sp.setValue(q.tail(nv - 6));
    post.setReference(sp);
    std::unique_ptr<tasks::TaskSE3Equality> swing;
    if (single) {
      swing.reset(new tasks::TaskSE3Equality("swing", robot, "r_foot_contact"));
      swing->Kp(300 * VectorXd::Ones(6));
      swing->Kd(30 * VectorXd::Ones(6));
      form.addMotionTask(*swing, 500.0, 1, 0.0);
      pinocchio::SE3 ref = robot.framePosition(data, model.getFrameId("r_foot_contact"));
      ref.translation()[2] += 0.05;
      swing->setReference(ref);
    }
    const int na = nv - 6;
    tasks::TaskActuationBounds act("actuation", robot);
    tasks::TaskJointBounds joint("joint", robot, 1e-3);
    if (limited) {
      const VectorXd tau_max = 0.8 * worst_ratio[single] * model.effortLimit.tail(na);
      act.setBounds(-tau_max, tau_max);
      form.addActuationTask(act, 1.0, 0, 0.0);
      const VectorXd v_max = model.velocityLimit.tail(na);
      joint.setVelocityBounds(-v_max, v_max);
      joint.setAccelerationBounds(-1000.0 * VectorXd::Ones(na), 1000.0 * VectorXd::Ones(na));
      form.addMotionTask(joint, 1.0, 0, 0.0);
    }
    auto *solver = solvers::SolverHQPFactory::createNewSolver(solvers::SOLVER_HQP_EIQUADPROG_FAST, "qp");
    solver->resize(form.nVar(), form.nEq(), form.nIn());
    if (!limited) {
      // the largest |τ| / effort limit at the nominal state, for the limited case's bounds
      const auto &sol = solver->solve(form.computeProblemData(0.0, q, VectorXd::Zero(nv)));
      const VectorXd tau = form.getActuatorForces(sol);
      worst_ratio[single] = tau.cwiseAbs().cwiseQuotient(model.effortLimit.tail(na)).maxCoeff();
    }
    std::vector<double> times;
    VectorXd qk = q, vk(nv);
    double sink = 0;
    int status = 0;
    for (int k = 0; k < ticks + 200; ++k) {
      const double s = std::sin(k * 0.01);
      for (int j = 0; j < nv - 6; ++j) qk[7 + j] = q[7 + j] + 0.01 * s * ((j % 5) - 2.0) / 2.0;
      for (int j = 0; j < nv; ++j) vk[j] = 0.05 * s * ((j % 7) - 3.0) / 3.0;
      auto t0 = std::chrono::steady_clock::now();
      const auto &hqp = form.computeProblemData(k * 1e-3, qk, vk);
      const auto &sol = solver->solve(hqp);
      const VectorXd &tau = form.getActuatorForces(sol);
      auto t1 = std::chrono::steady_clock::now();
      status |= sol.status;
      sink += tau[0];
      if (k >= 200) times.push_back(std::chrono::duration<double, std::micro>(t1 - t0).count());
    }
    const char *names[4] = {"double_support", "single_support", "double_support_limited", "single_support_limited"};
    std::printf("%s\"%s\": {\"p50_us\": %.2f, \"p99_us\": %.2f, \"ticks\": %d, \"status\": %d}", c_i ? ", " : "",
                names[c_i], pct(times, 0.5), pct(times, 0.99), ticks, status);
    delete solver;
    (void)sink;
  }
  std::printf(", \"tsid\": \"1.7.1\"}\n");
  return 0;
}
