#include <nanobind/stl/optional.h>
#include <nanobind/stl/string.h>
#include <nanobind/stl/vector.h>

#include <memory>
#include <optional>
#include <vector>

#include "arrays.hpp"
#include "ctrkit/control.hpp"
#include "ctrkit/tip_model.hpp"
#include "ctrkit/udp_master.hpp"

namespace ctrkit::py {
namespace {

const double* joints_of(const Robot& robot, InVector q) {
  if (static_cast<int>(q.shape(0)) != robot.num_joints())
    throw std::invalid_argument("expected " + std::to_string(robot.num_joints()) + " joint values");
  return q.data();
}

nb::dict drain(ControlLoop& loop, const Robot& robot) {
  std::vector<Telemetry> recs;
  {
    nb::gil_scoped_release release;
    Telemetry buf[256];
    while (true) {
      const size_t n = loop.drain(buf, 256);
      recs.insert(recs.end(), buf, buf + n);
      if (n < 256) break;
    }
  }
  const size_t m = recs.size(), nj = static_cast<size_t>(robot.num_joints());
  auto cycle = new_array_of<std::int64_t>({m});
  auto ik_iter = new_array_of<std::int32_t>({m});
  auto ik_status = new_array_of<std::int32_t>({m});
  auto safety = new_array_of<std::uint32_t>({m});
  OutArray time = new_array({m}), late = new_array({m}), ik_us = new_array({m}), cyc_us = new_array({m}),
           plant_age = new_array({m});
  OutArray mp = new_array({m, 3}), mt = new_array({m, 3}), tp = new_array({m, 3}), tt = new_array({m, 3});
  OutArray sp = new_array({m, 3}), st = new_array({m, 3}), force = new_array({m, 3}), tip_force = new_array({m, 3});
  OutArray qd = new_array({m, nj}), qm = new_array({m, nj});
  for (size_t r = 0; r < m; ++r) {
    const Telemetry& t = recs[r];
    cycle.data()[r] = static_cast<std::int64_t>(t.cycle);
    ik_iter.data()[r] = t.ik_iterations;
    ik_status.data()[r] = t.ik_status;
    safety.data()[r] = t.safety;
    time.data()[r] = t.time;
    late.data()[r] = t.lateness_us;
    ik_us.data()[r] = t.ik_us;
    cyc_us.data()[r] = t.cycle_us;
    plant_age.data()[r] = t.plant_age_s;
    for (int k = 0; k < 3; ++k) {
      mp.data()[3 * r + k] = t.master_p[k];
      mt.data()[3 * r + k] = t.master_t[k];
      tp.data()[3 * r + k] = t.target_p[k];
      tt.data()[3 * r + k] = t.target_t[k];
      sp.data()[3 * r + k] = t.slave_p[k];
      st.data()[3 * r + k] = t.slave_t[k];
      force.data()[3 * r + k] = t.force[k];
      tip_force.data()[3 * r + k] = t.tip_force[k];
    }
    for (size_t j = 0; j < nj; ++j) {
      qd.data()[r * nj + j] = t.q_desired[j];
      qm.data()[r * nj + j] = t.q_measured[j];
    }
  }
  nb::dict d;
  d["cycle"] = cycle;
  d["time"] = time;
  d["lateness_us"] = late;
  d["ik_us"] = ik_us;
  d["cycle_us"] = cyc_us;
  d["plant_age_s"] = plant_age;
  d["ik_iterations"] = ik_iter;
  d["ik_status"] = ik_status;
  d["safety"] = safety;
  d["master_position"] = mp;
  d["master_tangent"] = mt;
  d["target_position"] = tp;
  d["target_tangent"] = tt;
  d["q_desired"] = qd;
  d["q_measured"] = qm;
  d["slave_position"] = sp;
  d["slave_tangent"] = st;
  d["force"] = force;
  d["tip_force"] = tip_force;
  return d;
}

// The loop's IK stage over N commands (simulate_following), as a dict of arrays.
using InIntVector = nb::ndarray<const std::int32_t, nb::ndim<1>, nb::c_contig, nb::device::cpu>;

nb::dict records_dict(const std::vector<FollowRecord>& recs, size_t nj);

nb::dict following(const Robot& robot, CycleIK& ik, const LoopSettings& s, InIntVector max_evaluations,
                   InMatrix commands, InVector q0) {
  require_columns(commands, 6, "command array");
  const double* seed = joints_of(robot, q0);
  const size_t n = commands.shape(0), nj = static_cast<size_t>(robot.num_joints());
  if (max_evaluations.shape(0) != n) throw std::invalid_argument("need one max_evaluations a command");
  for (size_t r = 0; r < n; ++r)
    if (max_evaluations.data()[r] < 1 || max_evaluations.data()[r] > 100000)
      throw std::invalid_argument("max_evaluations must be in [1, 100000]");
  std::vector<FollowRecord> recs(n);
  {
    nb::gil_scoped_release release;
    simulate_following(robot, ik, s, max_evaluations.data(), commands.data(), n, seed, recs.data());
  }
  return records_dict(recs, nj);
}

nb::dict records_dict(const std::vector<FollowRecord>& recs, size_t nj) {
  const size_t n = recs.size();
  OutArray qd = new_array({n, nj}), tp = new_array({n, 3}), tt = new_array({n, 3}), pe = new_array({n}),
           ae = new_array({n});
  auto ev = new_array_of<std::int32_t>({n});
  auto it = new_array_of<std::int32_t>({n});
  auto st = new_array_of<std::int32_t>({n});
  auto sf = new_array_of<std::uint32_t>({n});
  for (size_t r = 0; r < n; ++r) {
    const FollowRecord& f = recs[r];
    for (size_t j = 0; j < nj; ++j) qd.data()[r * nj + j] = f.q_desired[j];
    for (int k = 0; k < 3; ++k) {
      tp.data()[3 * r + k] = f.target_p[k];
      tt.data()[3 * r + k] = f.target_t[k];
    }
    pe.data()[r] = f.position_error;
    ae.data()[r] = f.angle_error;
    ev.data()[r] = f.evaluations;
    it.data()[r] = f.iterations;
    st.data()[r] = f.status;
    sf.data()[r] = f.safety;
  }
  nb::dict d;
  d["q_desired"] = qd;
  d["target_position"] = tp;
  d["target_tangent"] = tt;
  d["position_error"] = pe;
  d["angle_error"] = ae;
  d["evaluations"] = ev;
  d["iterations"] = it;
  d["status"] = st;
  d["safety"] = sf;
  return d;
}

// The loop's IK stage as the bead task's planner runs it move after move: the
// IK's state (exact: its current point and Jacobian, on its branch) and the
// follower's carried from one run to the next as the loop carries them, and
// fork() to try a move and keep it or go back.
struct LoopIKSimulation {
  const Robot* robot = nullptr;
  const TipModel* model = nullptr;
  LoopSettings settings;
  std::unique_ptr<ExactCycleIK> exact;
  std::unique_ptr<ModelCycleIK> fitted;
  std::unique_ptr<CommandFollower> follower;

  CycleIK& ik() { return exact ? static_cast<CycleIK&>(*exact) : static_cast<CycleIK&>(*fitted); }
  void start(const double* q0) {
    validate(settings);
    follower = std::make_unique<CommandFollower>(*robot, ik(), settings);
    follower->reset(q0);
  }
  std::unique_ptr<LoopIKSimulation> fork() const {
    auto out = std::make_unique<LoopIKSimulation>();
    out->robot = robot;
    out->model = model;
    out->settings = settings;
    if (exact) {
      out->exact = std::make_unique<ExactCycleIK>(*robot);
      ExactIKState state;
      exact->save(state);
      out->exact->restore(state);
    } else {
      out->fitted = std::make_unique<ModelCycleIK>(*model);
    }
    out->start(follower->q_desired());
    out->follower->copy_state_from(*follower);
    return out;
  }
  nb::dict run(InIntVector budgets, InMatrix commands) {
    require_columns(commands, 6, "command array");
    const size_t n = commands.shape(0), nj = static_cast<size_t>(robot->num_joints());
    if (budgets.shape(0) != n) throw std::invalid_argument("need one max_evaluations a command");
    for (size_t r = 0; r < n; ++r)
      if (budgets.data()[r] < 1 || budgets.data()[r] > 100000)
        throw std::invalid_argument("max_evaluations must be in [1, 100000]");
    std::vector<FollowRecord> recs(n);
    {
      nb::gil_scoped_release release;
      for (size_t r = 0; r < n; ++r) {
        const IKResult* res = nullptr;
        FollowRecord& rec = recs[r];
        const double* c = commands.data() + 6 * r;
        rec.safety = follower->follow(c, c + 3, IKBudget{budgets.data()[r], 0.0}, res);
        for (size_t j = 0; j < nj; ++j) rec.q_desired[j] = follower->q_desired()[j];
        for (int k = 0; k < 3; ++k) {
          rec.target_p[k] = follower->target_position()[k];
          rec.target_t[k] = follower->target_tangent()[k];
        }
        rec.position_error = res->position_error;
        rec.angle_error = res->angle_error;
        rec.evaluations = res->evaluations;
        rec.iterations = res->iterations;
        rec.status = static_cast<int>(res->status);
      }
    }
    return records_dict(recs, nj);
  }
};

}  // namespace

// The external plant's settings from the Python arguments (one place for both loop kinds).
static ExternalPlantSettings external_plant_settings(const std::string& address, int port, bool allow_remote,
                                                     const LoopSettings& s) {
  ExternalPlantSettings e;
  e.address = address;
  e.port = port;
  e.allow_remote = allow_remote;
  e.timeout_s = s.plant_timeout_s;
  return e;
}

void bind_control(nb::module_& m) {
  nb::class_<LoopIKSimulation>(m, "LoopIKSimulation",
                               "The loop's IK stage (rate limits, the IK, the holds) as a planner simulates it: "
                               "run() continues from where the last run ended, fork() copies the state.")
      .def(
          "__init__",
          [](LoopIKSimulation* self, const Robot& robot, LoopSettings s, InVector q0) {
            new (self) LoopIKSimulation();
            self->robot = &robot;
            self->settings = s;
            self->exact = std::make_unique<ExactCycleIK>(robot);
            self->start(joints_of(robot, q0));
          },
          nb::arg("robot"), nb::arg("settings"), nb::arg("q0"), nb::keep_alive<1, 2>(),
          "The exact IK's stage (ExactCycleIK) from desired joints q0 (its first cycle cold, as the loop's).")
      .def(
          "__init__",
          [](LoopIKSimulation* self, const TipModel& model, LoopSettings s, InVector q0) {
            new (self) LoopIKSimulation();
            self->robot = &model.robot();
            self->model = &model;
            self->settings = s;
            self->fitted = std::make_unique<ModelCycleIK>(model);
            self->start(joints_of(model.robot(), q0));
          },
          nb::arg("model"), nb::arg("settings"), nb::arg("q0"), nb::keep_alive<1, 2>(),
          "The fitted model's stage (ModelCycleIK) from desired joints q0.")
      .def("run", &LoopIKSimulation::run, nb::arg("max_evaluations"), nb::arg("commands"),
           "One command a cycle (N x 6), cycle r within max_evaluations[r] evaluations (int32), no clock; "
           "the records as simulate_following's.")
      .def("fork", [](const LoopIKSimulation& s) { return s.fork().release(); }, nb::rv_policy::take_ownership,
           nb::keep_alive<0, 1>(), "A copy of the state: the same next cycles.")
      .def_prop_ro(
          "twist",
          [](const LoopIKSimulation& s) -> nb::object {
            const double* tw = s.exact ? s.exact->ik().current_twist() : nullptr;
            if (tw == nullptr) return nb::none();
            const size_t n = static_cast<size_t>(s.robot->num_tubes());
            OutArray t = new_array({n});
            for (size_t i = 0; i < n; ++i) t.data()[i] = tw[i];
            return nb::cast(t);
          },
          "The exact IK's branch at its current point (its twists), None without one or for a fitted model.");
  // The loop's IK stage (CommandFollower: rate limits, the IK, the holds) over a
  // planned move, with a budget in evaluations and no clock (repeatable): the
  // bead task's planner keeps only moves this follows.
  m.def(
      "simulate_following",
      [](const Robot& robot, LoopSettings s, InIntVector max_evaluations, InMatrix commands, InVector q0,
         std::optional<InVector> twist0) {
        ExactCycleIK ik(robot);
        const size_t n = static_cast<size_t>(robot.num_tubes());
        if (twist0) {
          if (twist0->shape(0) != n) throw std::invalid_argument("expected " + std::to_string(n) + " twists");
          if (!ik.warm_start(joints_of(robot, q0), twist0->data()))
            throw std::invalid_argument("no exact solution at q0 on the branch of twist0");
        }
        nb::dict d = following(robot, ik, s, max_evaluations, commands, q0);
        const double* tw = ik.ik().current_twist();
        if (tw != nullptr) {
          OutArray t = new_array({n});
          for (size_t i = 0; i < n; ++i) t.data()[i] = tw[i];
          d["twist"] = t;
        } else {
          d["twist"] = nb::none();
        }
        return d;
      },
      nb::arg("robot"), nb::arg("settings"), nb::arg("max_evaluations"), nb::arg("commands"), nb::arg("q0"),
      nb::arg("twist0").none() = nb::none(),
      "The exact IK's loop stage (ExactCycleIK) over N commands (N x 6), one a cycle (budget: max_evaluations[r], int32), from desired joints q0 "
      "(on the branch of twist0, a previous solution's twists; None: a cold start there, as the loop's first "
      "cycle). 'twist': the IK's branch at the end (None if it has none).");
  // The exact tips along a joint path on one branch (Newton from the previous row's
  // solution, no branch search; row 0 from twist0, or cold), as the loop's IK follows it.
  m.def(
      "exact_path_tips",
      [](const Robot& robot, InMatrix q, std::optional<InVector> twist0) {
        const size_t n = q.shape(0), nt = static_cast<size_t>(robot.num_tubes());
        require_columns(q, static_cast<size_t>(robot.num_joints()), "joint array");
        if (twist0 && twist0->shape(0) != nt) throw std::invalid_argument("expected " + std::to_string(nt) + " twists");
        OutArray p = new_array({n, 3}), t = new_array({n, 3}), tw = new_array({n, nt}), stab = new_array({n});
        auto ok = new_array_of<bool>({n});
        {
          nb::gil_scoped_release release;
          FKSettings fs;
          fs.cold_search = false;
          ForwardKinematics track(robot, fs);
          ForwardKinematics cold(robot);
          double prev[kMaxTubes] = {};
          bool have = twist0.has_value();
          if (have)
            for (size_t i = 0; i < nt; ++i) prev[i] = twist0->data()[i];
          for (size_t r = 0; r < n; ++r) {
            const FKResult& res = have ? track.solve(q.data() + r * robot.num_joints(), prev)
                                       : cold.solve(q.data() + r * robot.num_joints());
            ok.data()[r] = res.converged;
            stab.data()[r] = res.stability;
            for (int k = 0; k < 3; ++k) {
              p.data()[3 * r + k] = res.tip.p[k];
              t.data()[3 * r + k] = res.tip.R(k, 2);
            }
            for (size_t i = 0; i < nt; ++i) tw.data()[r * nt + i] = res.twist[i];
            have = res.converged;
            if (have)
              for (size_t i = 0; i < nt; ++i) prev[i] = res.twist[i];
          }
        }
        nb::dict d;
        d["position"] = p;
        d["tangent"] = t;
        d["twist"] = tw;
        d["stability"] = stab;
        d["converged"] = ok;
        return d;
      },
      nb::arg("robot"), nb::arg("q"), nb::arg("twist0").none() = nb::none(),
      "Exact tips of joint rows q (N x num_joints) on one branch: row 0 by Newton from twist0 (None: cold), "
      "each next row from the previous row's solution.");
  m.def(
      "simulate_following",
      [](const TipModel& model, LoopSettings s, InIntVector max_evaluations, InMatrix commands, InVector q0) {
        ModelCycleIK ik(model);
        return following(model.robot(), ik, s, max_evaluations, commands, q0);
      },
      nb::arg("model"), nb::arg("settings"), nb::arg("max_evaluations"), nb::arg("commands"), nb::arg("q0"),
      "The fitted model's loop stage (ModelCycleIK) over N commands (N x 6), one a cycle, from desired joints q0.");
  // The scripted master's command at given times, as the loop samples it (the
  // same MasterTrajectory): for planners that check a trajectory offline.
  m.def(
      "sample_waypoints",
      [](InVector times, InMatrix positions, InMatrix tangents, bool linear, InVector at) {
        const size_t n = times.shape(0), k = at.shape(0);
        require_columns(positions, 3, "positions");
        require_columns(tangents, 3, "tangents");
        if (positions.shape(0) != n || tangents.shape(0) != n)
          throw std::invalid_argument("need as many positions and tangents as times");
        const MasterTrajectory tr = MasterTrajectory::waypoints(
            std::vector<double>(times.data(), times.data() + n),
            std::vector<double>(positions.data(), positions.data() + 3 * n),
            std::vector<double>(tangents.data(), tangents.data() + 3 * n), linear);
        OutArray p = new_array({k, 3}), t = new_array({k, 3});
        size_t cursor = 0;
        for (size_t i = 0; i < k; ++i)
          if (!tr.sample(at.data()[i], cursor, p.data() + 3 * i, t.data() + 3 * i))
            throw std::invalid_argument("sample time " + std::to_string(i) +
                                        " is after the trajectory's end or not finite");
        return nb::make_tuple(p, t);
      },
      nb::arg("times"), nb::arg("positions"), nb::arg("tangents"), nb::arg("linear"), nb::arg("at"));
  nb::class_<ActuatorSettings>(m, "ActuatorSettings")
      .def(nb::init<>())
      .def_rw("max_velocity", &ActuatorSettings::max_velocity)
      .def_rw("max_acceleration", &ActuatorSettings::max_acceleration)
      .def_rw("viscous", &ActuatorSettings::viscous)
      .def_rw("coulomb", &ActuatorSettings::coulomb)
      .def_rw("encoder_resolution", &ActuatorSettings::encoder_resolution)
      .def_rw("kp", &ActuatorSettings::kp)
      .def_rw("ki", &ActuatorSettings::ki)
      .def_rw("kd", &ActuatorSettings::kd);
  auto vec3_get = [](const Vec3& v) { return nb::make_tuple(v[0], v[1], v[2]); };
  auto vec3_set = [](Vec3& v, const std::vector<double>& x, const char* what) {
    if (x.size() != 3) throw std::invalid_argument(std::string(what) + " takes 3 values (x, y, z)");
    v = Vec3(x[0], x[1], x[2]);
  };
  nb::class_<TipLoadSettings>(m, "TipLoadSettings")
      .def(nb::init<>())
      .def_prop_rw("force", [=](const TipLoadSettings& s) { return vec3_get(s.force); },
                   [=](TipLoadSettings& s, const std::vector<double>& x) { vec3_set(s.force, x, "force"); })
      .def_rw("contact", &TipLoadSettings::contact)
      .def_prop_rw("plane_point", [=](const TipLoadSettings& s) { return vec3_get(s.plane_point); },
                   [=](TipLoadSettings& s, const std::vector<double>& x) { vec3_set(s.plane_point, x, "plane_point"); })
      .def_prop_rw("plane_normal", [=](const TipLoadSettings& s) { return vec3_get(s.plane_normal); },
                   [=](TipLoadSettings& s, const std::vector<double>& x) { vec3_set(s.plane_normal, x, "plane_normal"); })
      .def_rw("stiffness", &TipLoadSettings::stiffness)
      .def_rw("stiffness_unit", &TipLoadSettings::stiffness_unit)
      .def_prop_rw("feedback", [](const TipLoadSettings& s) { return std::string(force_feedback_name(s.feedback)); },
                   [](TipLoadSettings& s, const std::string& mode) {
                     for (ForceFeedback f : {ForceFeedback::kPositionError, ForceFeedback::kTipLoad, ForceFeedback::kBoth})
                       if (mode == force_feedback_name(f)) {
                         s.feedback = f;
                         return;
                       }
                     throw std::invalid_argument("feedback must be position_error, tip_load or both, got '" + mode + "'");
                   })
      .def_rw("feedback_scale", &TipLoadSettings::feedback_scale)
      .def_prop_ro("active", &TipLoadSettings::active);
  nb::class_<PlantSettings>(m, "PlantSettings")
      .def(nb::init<>())
      .def_rw("rotation", &PlantSettings::rotation)
      .def_rw("translation", &PlantSettings::translation)
      .def_rw("load", &PlantSettings::load);
  nb::class_<TipLoadModel>(m, "TipLoadModel")
      .def("__init__",
           [](TipLoadModel* self, const Robot& robot, const TipLoadSettings& load, int max_iterations) {
             LoadedFKSettings f;
             f.max_iterations = max_iterations;
             new (self) TipLoadModel(robot, load, f);
           },
           nb::arg("robot"), nb::arg("load"), nb::arg("max_iterations") = 30,
           "The tip under a plant's load (constant force, contact plane): control/tip_load.hpp.")
      .def("solve",
           [](TipLoadModel& t, InVector q, bool warm) {
             if (static_cast<int>(q.shape(0)) != t.robot().num_joints())
               throw std::invalid_argument("expected " + std::to_string(t.robot().num_joints()) + " joint values");
             const std::string err = t.robot().check_joints(q.data(), t.robot().num_joints(), false);
             if (!err.empty()) throw std::invalid_argument(err);
             const TipLoadModel::Result& r = t.solve(q.data(), warm);
             nb::dict d;
             OutArray p = new_array({3}), tan = new_array({3}), f = new_array({3});
             for (int k = 0; k < 3; ++k) {
               p.data()[k] = r.tip ? r.tip->tip.p[k] : 0.0;
               tan.data()[k] = r.tip ? r.tip->tip.R(k, 2) : 0.0;
               f.data()[k] = r.force[k];
             }
             d["position"] = p;
             d["tangent"] = tan;
             d["force"] = f;
             d["contact_force"] = r.contact_force;
             d["penetration"] = r.penetration;
             d["converged"] = r.converged;
             d["loaded_converged"] = r.loaded_converged;
             d["solves"] = r.solves;
             return d;
           },
           nb::arg("q"), nb::arg("warm") = false);
  nb::class_<LoopSettings>(m, "LoopSettings")
      .def(nb::init<>())
      .def_rw("rate_hz", &LoopSettings::rate_hz)
      .def_rw("watchdog_s", &LoopSettings::watchdog_s)
      .def_rw("max_tip_speed", &LoopSettings::max_tip_speed)
      .def_rw("max_tangent_rate", &LoopSettings::max_tangent_rate)
      .def_rw("workspace_tolerance", &LoopSettings::workspace_tolerance)
      .def_rw("force_gain", &LoopSettings::force_gain)
      .def_rw("force_limit", &LoopSettings::force_limit)
      .def_rw("ik_budget_us", &LoopSettings::ik_budget_us)
      .def_rw("ik_max_iterations", &LoopSettings::ik_max_iterations)
      .def_rw("max_command_distance", &LoopSettings::max_command_distance)
      .def_rw("fk_max_iterations", &LoopSettings::fk_max_iterations)
      .def_rw("plant_timeout_s", &LoopSettings::plant_timeout_s)
      .def_rw("request_realtime", &LoopSettings::request_realtime);

  // The one definition of the safety bits (control/safety_flags.hpp).
  nb::dict flags, meanings;
  for (const SafetyFlagInfo& f : kSafetyFlags) {
    flags[f.name] = f.bit;
    meanings[f.name] = f.meaning;
  }
  m.attr("SAFETY_FLAGS") = flags;
  m.attr("SAFETY_MEANINGS") = meanings;
  m.attr("SAFETY_NO_COMMAND") = kSafetyNoCommand;
  m.attr("SAFETY_FAULTS") = kSafetyFaults;
  // The exact IK's stability margin in the loop (ExactCycleIK): planners that simulate the loop use it.
  m.attr("EXACT_LOOP_STABILITY_MARGIN") = ExactCycleIK::kLoopStabilityMargin;

  nb::class_<SimulatedJoints>(m, "SimulatedJoints")
      .def(nb::init<const Robot&, PlantSettings>(), nb::arg("robot"), nb::arg("plant") = PlantSettings(),
           nb::keep_alive<1, 2>())
      .def("reset", [](SimulatedJoints& s, InVector q) {
        if (static_cast<int>(q.shape(0)) != s.num_joints()) throw std::invalid_argument("wrong number of joints");
        s.reset(q.data());
      })
      .def("step", [](SimulatedJoints& s, InVector a, double dt) {
        if (static_cast<int>(a.shape(0)) != s.num_joints()) throw std::invalid_argument("wrong number of joints");
        if (!(dt > 0 && dt < 1)) throw std::invalid_argument("dt must be in (0, 1) s");
        s.step(a.data(), dt);
      })
      .def("measured", [](const SimulatedJoints& s) {
        OutArray q = new_array({static_cast<size_t>(s.num_joints())});
        s.measured(q.data());
        return q;
      })
      .def("velocity", [](const SimulatedJoints& s) {
        OutArray v = new_array({static_cast<size_t>(s.num_joints())});
        for (int j = 0; j < s.num_joints(); ++j) v.data()[j] = s.velocity()[j];
        return v;
      });

  nb::class_<ControlLoop>(m, "ControlLoop")
      .def(
          "__init__",
          [](ControlLoop* self, const TipModel& model, LoopSettings s, PlantSettings p, const Robot* robot) {
            // `robot`: the robot as its file gives it, for the loop's exact model (a
            // model file's embedded robot may not say that its stiffness is relative).
            if (robot != nullptr && (robot->num_joints() != model.robot().num_joints() ||
                                     robot->num_tubes() != model.robot().num_tubes()))
              throw std::invalid_argument("the robot's joints differ from the model's");
            new (self) ControlLoop(model, robot != nullptr ? *robot : model.robot(), s, p);
          },
          nb::arg("model"), nb::arg("settings") = LoopSettings(), nb::arg("plant") = PlantSettings(),
          nb::arg("robot").none() = nb::none(), nb::keep_alive<1, 2>(), nb::keep_alive<1, 5>(),
          "The real-time model's IK driving the simulated robot; the exact model of the measured "
          "joints is `robot`'s (default: the model's).")
      .def(
          "__init__",
          [](ControlLoop* self, const Robot& robot, LoopSettings s, PlantSettings p) {
            new (self) ControlLoop(robot, std::make_unique<ExactCycleIK>(robot),
                                   std::make_unique<SimulatedPlant>(robot, p), s, p);
          },
          nb::arg("robot"), nb::arg("settings") = LoopSettings(), nb::arg("plant") = PlantSettings(),
          nb::keep_alive<1, 2>(),
          "The exact model's IK (no fitted model) driving the simulated robot.")
      .def_static(
          "with_external_plant",
          [](const TipModel& model, LoopSettings s, PlantSettings p, const std::string& address, int port,
             bool allow_remote) {
            const ExternalPlantSettings e = external_plant_settings(address, port, allow_remote, s);
            return new ControlLoop(model.robot(), std::make_unique<ModelCycleIK>(model),
                                   std::make_unique<ExternalPlant>(model.robot(), e), s, p);
          },
          nb::arg("model"), nb::arg("settings") = LoopSettings(), nb::arg("plant") = PlantSettings(),
          nb::arg("address") = "127.0.0.1", nb::arg("port") = 0, nb::arg("allow_remote") = false,
          nb::keep_alive<0, 1>(), nb::rv_policy::take_ownership,
          "The real-time model's IK driving an actuator driver process (docs/actuator-protocol.md).")
      .def_static(
          "with_external_plant",
          [](const Robot& robot, LoopSettings s, PlantSettings p, const std::string& address, int port,
             bool allow_remote) {
            const ExternalPlantSettings e = external_plant_settings(address, port, allow_remote, s);
            return new ControlLoop(robot, std::make_unique<ExactCycleIK>(robot),
                                   std::make_unique<ExternalPlant>(robot, e), s, p);
          },
          nb::arg("robot"), nb::arg("settings") = LoopSettings(), nb::arg("plant") = PlantSettings(),
          nb::arg("address") = "127.0.0.1", nb::arg("port") = 0, nb::arg("allow_remote") = false,
          nb::keep_alive<0, 1>(), nb::rv_policy::take_ownership,
          "The exact model's IK driving an actuator driver process.")
      .def(
          "start",
          [](ControlLoop& l, const TipModel& m, InVector q, double plant_timeout_s) {
            const double* q0 = joints_of(m.robot(), q);
            nb::gil_scoped_release release;  // an external plant may wait for its driver
            l.start(q0, plant_timeout_s);
          },
          nb::arg("model"), nb::arg("q0"), nb::arg("plant_timeout_s") = 5.0)
      .def(
          "start",
          [](ControlLoop& l, const Robot& r, InVector q, double plant_timeout_s) {
            const double* q0 = joints_of(r, q);
            nb::gil_scoped_release release;
            l.start(q0, plant_timeout_s);
          },
          nb::arg("robot"), nb::arg("q0"), nb::arg("plant_timeout_s") = 5.0)
      .def("stop", [](ControlLoop& l) {
        nb::gil_scoped_release release;
        l.stop();
      })
      .def("command",
           [](ControlLoop& l, InVector p, InVector t) {
             if (p.shape(0) != 3 || t.shape(0) != 3) throw std::invalid_argument("position and tangent take 3 values");
             l.command(p.data(), t.data());
           })
      .def("set_waypoints",
           [](ControlLoop& l, InVector times, InMatrix positions, InMatrix tangents, bool linear) {
             const size_t n = times.shape(0);
             require_columns(positions, 3, "positions");
             require_columns(tangents, 3, "tangents");
             if (positions.shape(0) != n || tangents.shape(0) != n)
               throw std::invalid_argument("need as many positions and tangents as times");
             l.set_trajectory(MasterTrajectory::waypoints(
                 std::vector<double>(times.data(), times.data() + n),
                 std::vector<double>(positions.data(), positions.data() + 3 * n),
                 std::vector<double>(tangents.data(), tangents.data() + 3 * n), linear));
           },
           nb::arg("times"), nb::arg("positions"), nb::arg("tangents"), nb::arg("linear") = false)
      .def("set_sinusoid",
           [](ControlLoop& l, InVector center, InVector tangent, InVector direction, double amplitude,
              double frequency, double duration) {
             if (center.shape(0) != 3 || tangent.shape(0) != 3 || direction.shape(0) != 3)
               throw std::invalid_argument("center, tangent and direction take 3 values");
             l.set_trajectory(MasterTrajectory::sinusoid(center.data(), tangent.data(), direction.data(), amplitude,
                                                         frequency, duration));
           })
      .def("drain", [](ControlLoop& l, const TipModel& m) { return drain(l, m.robot()); })
      .def("drain", [](ControlLoop& l, const Robot& r) { return drain(l, r); })
      .def("feedback", [](const ControlLoop& l) {
        double f[3], sp[3];
        std::uint32_t safety = 0;
        l.feedback(f, sp, safety);
        return nb::make_tuple(nb::make_tuple(f[0], f[1], f[2]), nb::make_tuple(sp[0], sp[1], sp[2]), safety);
      })
      .def("external_stats", [](ControlLoop& l) {
        auto* e = dynamic_cast<ExternalPlant*>(&l.plant());
        if (e == nullptr) throw std::invalid_argument("the loop drives a simulated plant");
        const ExternalPlantStats s = e->stats();
        nb::dict d;
        d["received"] = s.received;
        d["accepted"] = s.accepted;
        d["malformed"] = s.malformed;
        d["corrupted"] = s.corrupted;
        d["not_finite"] = s.not_finite;
        d["stale"] = s.stale;
        d["foreign_session"] = s.foreign_session;
        d["faults"] = s.faults;
        d["commands_sent"] = s.commands_sent;
        d["lost"] = s.lost;
        return d;
      })
      .def_prop_ro("plant_port", [](ControlLoop& l) {
        auto* e = dynamic_cast<ExternalPlant*>(&l.plant());
        return e == nullptr ? -1 : e->port();
      })
      .def_prop_ro("running", &ControlLoop::running)
      .def_prop_ro("fault", &ControlLoop::fault)
      .def_prop_ro("fault_message", &ControlLoop::fault_message)
      .def_prop_ro("trajectory_done", &ControlLoop::trajectory_done)
      .def_prop_ro("cycles", &ControlLoop::cycles)
      .def_prop_ro("deadline_misses", &ControlLoop::deadline_misses)
      .def_prop_ro("ik_budget_exceeded", &ControlLoop::ik_budget_exceeded)
      .def_prop_ro("mailbox_busy", &ControlLoop::mailbox_busy)
      .def_prop_ro("realtime_granted", &ControlLoop::realtime_granted)
      .def_prop_ro("memory_locked", &ControlLoop::memory_locked)
      .def_prop_ro("ik", &ControlLoop::ik_name)
      .def_prop_ro("dropped", &ControlLoop::telemetry_dropped)
      .def_prop_ro("time", &ControlLoop::time);

  nb::class_<UdpMaster>(m, "UdpMaster")
      .def(nb::init<ControlLoop&, const std::string&, int, bool, double>(), nb::arg("loop"),
           nb::arg("address") = "127.0.0.1", nb::arg("port") = 0, nb::arg("allow_remote") = false,
           nb::arg("session_timeout_s") = 0.2, nb::keep_alive<1, 2>())
      .def_prop_ro("port", &UdpMaster::port)
      .def("start", &UdpMaster::start)
      .def("stop", [](UdpMaster& u) {
        nb::gil_scoped_release release;
        u.stop();
      })
      .def("stats", [](const UdpMaster& u) {
        const UdpMasterStats s = u.stats();
        nb::dict d;
        d["received"] = s.received;
        d["accepted"] = s.accepted;
        d["malformed"] = s.malformed;
        d["corrupted"] = s.corrupted;
        d["stale"] = s.stale;
        d["not_finite"] = s.not_finite;
        d["clutched"] = s.clutched;
        d["foreign_session"] = s.foreign_session;
        d["sessions"] = s.sessions;
        d["feedback_sent"] = s.feedback_sent;
        return d;
      });
}

}  // namespace ctrkit::py
