// The control core (include/ctrkit/control/) as Python sees it: settings, the
// IK strategies and plants as objects, the loop composed of them as in C++,
// records as byte arrays with a declared layout (records.hpp). No logic here:
// each binding checks array shapes and calls one C++ function.
#include <nanobind/stl/optional.h>
#include <nanobind/stl/shared_ptr.h>
#include <nanobind/stl/string.h>
#include <nanobind/stl/vector.h>

#include <cstddef>
#include <memory>
#include <optional>
#include <vector>

#include "arrays.hpp"
#include "ctrkit/control.hpp"
#include "ctrkit/forward_kinematics.hpp"
#include "ctrkit/tip_model.hpp"
#include "records.hpp"

namespace ctrkit::py {
using namespace ctrkit::control;
namespace {

using InIntVector = nb::ndarray<const std::int32_t, nb::ndim<1>, nb::c_contig, nb::device::cpu>;

const double* joints_of(const Robot& robot, InVector q) {
  if (static_cast<int>(q.shape(0)) != robot.num_joints())
    throw std::invalid_argument("expected " + std::to_string(robot.num_joints()) + " joint values, got " +
                                std::to_string(q.shape(0)));
  return q.data();
}

const double* twists_of(const Robot& robot, InVector t) {
  if (static_cast<int>(t.shape(0)) != robot.num_tubes())
    throw std::invalid_argument("expected " + std::to_string(robot.num_tubes()) + " twists, got " +
                                std::to_string(t.shape(0)));
  return t.data();
}

const double* three(InVector v, const char* what) {
  if (v.shape(0) != 3) throw std::invalid_argument(std::string(what) + " takes 3 values");
  return v.data();
}

nb::object optional_twists(const double* tw, const Robot& robot) {
  if (tw == nullptr) return nb::none();
  const size_t n = static_cast<size_t>(robot.num_tubes());
  OutArray t = new_array({n});
  for (size_t i = 0; i < n; ++i) t.data()[i] = tw[i];
  return nb::cast(t);
}

#define CTRKIT_FIELD(T, member, name, format, extent) \
  RecordField { name, offsetof(T, member), format, Extent::extent }

nb::dict telemetry_layout() {
  using T = Telemetry;
  return record_layout(sizeof(T), {
      CTRKIT_FIELD(T, cycle, "cycle", "<u8", kScalar),
      CTRKIT_FIELD(T, time, "time", "<f8", kScalar),
      CTRKIT_FIELD(T, lateness_us, "lateness_us", "<f8", kScalar),
      CTRKIT_FIELD(T, ik_us, "ik_us", "<f8", kScalar),
      CTRKIT_FIELD(T, cycle_us, "cycle_us", "<f8", kScalar),
      CTRKIT_FIELD(T, plant_age_s, "plant_age_s", "<f8", kScalar),
      CTRKIT_FIELD(T, ik_iterations, "ik_iterations", "<i4", kScalar),
      CTRKIT_FIELD(T, ik_status, "ik_status", "<i4", kScalar),
      CTRKIT_FIELD(T, safety, "safety", "<u4", kScalar),
      CTRKIT_FIELD(T, master_p, "master_position", "<f8", kThree),
      CTRKIT_FIELD(T, master_t, "master_tangent", "<f8", kThree),
      CTRKIT_FIELD(T, target_p, "target_position", "<f8", kThree),
      CTRKIT_FIELD(T, target_t, "target_tangent", "<f8", kThree),
      CTRKIT_FIELD(T, q_desired, "q_desired", "<f8", kJoints),
      CTRKIT_FIELD(T, q_measured, "q_measured", "<f8", kJoints),
      CTRKIT_FIELD(T, v_measured, "v_measured", "<f8", kJoints),
      CTRKIT_FIELD(T, slave_p, "slave_position", "<f8", kThree),
      CTRKIT_FIELD(T, slave_t, "slave_tangent", "<f8", kThree),
      CTRKIT_FIELD(T, force, "force", "<f8", kThree),
      CTRKIT_FIELD(T, tip_force, "tip_force", "<f8", kThree),
      CTRKIT_FIELD(T, clearance, "clearance", "<f8", kScalar),
      CTRKIT_FIELD(T, wall_force, "wall_force", "<f8", kThree),
  });
}

nb::dict follow_record_layout() {
  using T = FollowRecord;
  return record_layout(sizeof(T), {
      CTRKIT_FIELD(T, q_desired, "q_desired", "<f8", kJoints),
      CTRKIT_FIELD(T, target_p, "target_position", "<f8", kThree),
      CTRKIT_FIELD(T, target_t, "target_tangent", "<f8", kThree),
      CTRKIT_FIELD(T, position_error, "position_error", "<f8", kScalar),
      CTRKIT_FIELD(T, angle_error, "angle_error", "<f8", kScalar),
      CTRKIT_FIELD(T, evaluations, "evaluations", "<i4", kScalar),
      CTRKIT_FIELD(T, iterations, "iterations", "<i4", kScalar),
      CTRKIT_FIELD(T, status, "status", "<i4", kScalar),
      CTRKIT_FIELD(T, safety, "safety", "<u4", kScalar),
      CTRKIT_FIELD(T, clearance, "clearance", "<f8", kScalar),
  });
}

nb::dict path_tip_layout() {
  using T = PathTip;
  return record_layout(sizeof(T), {
      CTRKIT_FIELD(T, position, "position", "<f8", kThree),
      CTRKIT_FIELD(T, tangent, "tangent", "<f8", kThree),
      CTRKIT_FIELD(T, twist, "twist", "<f8", kTubes),
      CTRKIT_FIELD(T, stability, "stability", "<f8", kScalar),
      CTRKIT_FIELD(T, converged, "converged", "?", kScalar),
  });
}

#undef CTRKIT_FIELD

nb::ndarray<nb::numpy, std::uint8_t> drain(ControlLoop& loop) {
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
  return record_bytes(recs.data(), recs.size());
}

nb::ndarray<nb::numpy, std::uint8_t> run_simulation(FollowerSimulation& sim, InIntVector budgets,
                                                    InMatrix commands) {
  require_columns(commands, 6, "command array");
  const size_t n = commands.shape(0);
  if (budgets.shape(0) != n) throw std::invalid_argument("need one max_evaluations a command");
  std::vector<FollowRecord> recs(n);
  {
    nb::gil_scoped_release release;
    sim.run(budgets.data(), commands.data(), n, recs.data());
  }
  return record_bytes(recs.data(), n);
}

void bind_settings(nb::module_& m) {
  nb::class_<IKBudget>(m, "IKBudget", "Per-cycle limits of the loop's IK (control/loop_settings.hpp).")
      .def(nb::init<>())
      .def_rw("max_evaluations", &IKBudget::max_evaluations)
      .def_rw("max_microseconds", &IKBudget::max_microseconds);
  nb::class_<PlantCheckSettings>(m, "PlantCheckSettings",
                                 "Bounds of the checks on every measurement (control/plant_checks.hpp).")
      .def(nb::init<>())
      .def_rw("rotation_tolerance", &PlantCheckSettings::rotation_tolerance)
      .def_rw("translation_tolerance", &PlantCheckSettings::translation_tolerance)
      .def_rw("velocity_margin", &PlantCheckSettings::velocity_margin)
      .def_rw("velocity_window_s", &PlantCheckSettings::velocity_window_s)
      .def_rw("velocity_agreement", &PlantCheckSettings::velocity_agreement)
      .def_rw("rotation_following_error", &PlantCheckSettings::rotation_following_error)
      .def_rw("translation_following_error", &PlantCheckSettings::translation_following_error)
      .def_rw("following_window_s", &PlantCheckSettings::following_window_s);
  nb::class_<AnatomySettings>(m, "AnatomySettings",
                              "The anatomy the loop works in (control/loop_settings.hpp): the measured joints' clearance, "
                              "the IK's, the virtual fixture.")
      .def(nb::init<>())
      .def_prop_rw(
          "anatomy",
          [](const AnatomySettings& a) { return std::const_pointer_cast<Anatomy>(a.anatomy); },
          [](AnatomySettings& a, std::shared_ptr<Anatomy> v) { a.anatomy = std::move(v); }, nb::arg("anatomy").none(),
          "the meshes with their grid built (None: no anatomy)")
      .def_rw("clearance", &AnatomySettings::clearance, "m: the scene's")
      .def_rw("command_margin", &AnatomySettings::command_margin, "m: the commanded joints kept this much clearer")
      .def_rw("sample_spacing", &AnatomySettings::sample_spacing, "m along the backbone")
      .def_rw("fixture_range", &AnatomySettings::fixture_range, "m above the margin where the wall force fades out")
      .def_rw("fixture_stiffness", &AnatomySettings::fixture_stiffness, "N/m");
  nb::class_<LoopSettings>(m, "LoopSettings", "The loop's settings (control/loop_settings.hpp).")
      .def(nb::init<>())
      .def_rw("rate_hz", &LoopSettings::rate_hz)
      .def_rw("watchdog_s", &LoopSettings::watchdog_s)
      .def_rw("max_tip_speed", &LoopSettings::max_tip_speed)
      .def_rw("max_tangent_rate", &LoopSettings::max_tangent_rate)
      .def_rw("workspace_tolerance", &LoopSettings::workspace_tolerance)
      .def_rw("max_command_distance", &LoopSettings::max_command_distance)
      .def_rw("force_gain", &LoopSettings::force_gain)
      .def_rw("force_limit", &LoopSettings::force_limit)
      .def_rw("ik_budget", &LoopSettings::ik_budget)
      .def_rw("fk_max_iterations", &LoopSettings::fk_max_iterations)
      .def_rw("plant_checks", &LoopSettings::plant_checks)
      .def_rw("request_realtime", &LoopSettings::request_realtime)
      .def_rw("anatomy", &LoopSettings::anatomy)
      .def("validate", [](const LoopSettings& s) { validate(s); });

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
                     if (!force_feedback_from_name(mode, s.feedback))
                       throw std::invalid_argument("feedback must be position_error, tip_load or both, got '" + mode +
                                                   "'");
                   })
      .def_rw("feedback_scale", &TipLoadSettings::feedback_scale)
      .def_prop_ro("active", &TipLoadSettings::active);
  nb::class_<PlantSettings>(m, "PlantSettings", "A plant file's settings: the actuators, the PID gains, the tip load.")
      .def(nb::init<>())
      .def_rw("rotation", &PlantSettings::rotation)
      .def_rw("translation", &PlantSettings::translation)
      .def_rw("load", &PlantSettings::load);
  nb::class_<ExternalPlantSettings>(m, "ExternalPlantSettings")
      .def(nb::init<>())
      .def_rw("address", &ExternalPlantSettings::address)
      .def_rw("port", &ExternalPlantSettings::port)
      .def_rw("allow_remote", &ExternalPlantSettings::allow_remote)
      .def_rw("lost_after_s", &ExternalPlantSettings::lost_after_s)
      .def_rw("secret", &ExternalPlantSettings::secret);
}

void bind_strategies(nb::module_& m) {
  nb::class_<CycleIK>(m, "CycleIK", "The loop's IK strategy (control/cycle_ik.hpp).")
      .def_prop_ro("name", &CycleIK::name);
  nb::class_<ModelCycleIK, CycleIK>(m, "ModelCycleIK", "The fitted model's IK, for the loop.")
      .def(nb::init<const TipModel&>(), nb::arg("model"), nb::keep_alive<1, 2>());
  nb::class_<ExactCycleIK, CycleIK>(m, "ExactCycleIK",
                                    "The exact model's IK with the loop's stability margin, for the loop.")
      .def(nb::init<const Robot&>(), nb::arg("robot"), nb::keep_alive<1, 2>());

  nb::class_<Plant>(m, "Plant", "What the loop drives (control/plant.hpp).")
      .def_prop_ro("num_joints", &Plant::num_joints);
  nb::class_<SimulatedPlant, Plant>(m, "SimulatedPlant", "The simulated robot's joints (control/simulated_plant.hpp).")
      .def(nb::init<const Robot&, PlantSettings>(), nb::arg("robot"), nb::arg("settings"), nb::keep_alive<1, 2>());
  nb::class_<ExternalPlantStats>(m, "ExternalPlantStats")
      .def_ro("received", &ExternalPlantStats::received)
      .def_ro("accepted", &ExternalPlantStats::accepted)
      .def_ro("malformed", &ExternalPlantStats::malformed)
      .def_ro("corrupted", &ExternalPlantStats::corrupted)
      .def_ro("not_finite", &ExternalPlantStats::not_finite)
      .def_ro("stale", &ExternalPlantStats::stale)
      .def_ro("foreign_session", &ExternalPlantStats::foreign_session)
      .def_ro("unauthenticated", &ExternalPlantStats::unauthenticated)
      .def_ro("faults", &ExternalPlantStats::faults)
      .def_ro("commands_sent", &ExternalPlantStats::commands_sent)
      .def_ro("lost", &ExternalPlantStats::lost);
  nb::class_<ExternalPlant, Plant>(m, "ExternalPlant",
                                   "A motor-driver process over UDP (control/external_plant.hpp, "
                                   "docs/actuator-protocol.md).")
      .def(nb::init<const Robot&, ExternalPlantSettings>(), nb::arg("robot"), nb::arg("settings"))
      .def_prop_ro("port", &ExternalPlant::port)
      .def_prop_ro("secret", &ExternalPlant::secret)
      .def("stats", &ExternalPlant::stats);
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
  nb::class_<TipLoadModel>(m, "TipLoadModel")
      .def("__init__",
           [](TipLoadModel* self, const Robot& robot, const TipLoadSettings& load, int max_iterations) {
             LoadedFKSettings f;
             f.max_iterations = max_iterations;
             new (self) TipLoadModel(robot, load, f);
           },
           nb::arg("robot"), nb::arg("load"), nb::arg("max_iterations") = 30, nb::keep_alive<1, 2>(),
           "The tip under a plant's load (constant force, contact plane): control/tip_load.hpp.")
      .def("solve",
           [](TipLoadModel& t, InVector q, bool warm) {
             const double* qv = joints_of(t.robot(), q);
             const std::string err = t.robot().check_joints(qv, t.robot().num_joints(), false);
             if (!err.empty()) throw std::invalid_argument(err);
             const TipLoadModel::Result& r = t.solve(qv, warm);
             OutArray p = new_array({3}), tan = new_array({3}), f = new_array({3});
             for (int k = 0; k < 3; ++k) {
               p.data()[k] = r.tip ? r.tip->tip.p[k] : 0.0;
               tan.data()[k] = r.tip ? r.tip->tip.R(k, 2) : 0.0;
               f.data()[k] = r.force[k];
             }
             return dict_of("position", p, "tangent", tan, "force", f, "contact_force", r.contact_force,
                            "penetration", r.penetration, "converged", r.converged,
                            "loaded_converged", r.loaded_converged, "solves", r.solves);
           },
           nb::arg("q"), nb::arg("warm") = false);
}

void bind_loop(nb::module_& m) {
  nb::class_<PlantChecks>(m, "PlantChecks", "What the measurement checks tripped on (control/plant_checks.hpp).")
      .def_prop_ro("latched", &PlantChecks::latched)
      .def_prop_ro("tripped_joint", &PlantChecks::tripped_joint)
      .def_prop_ro("tripped_value", &PlantChecks::tripped_value);
  nb::class_<ControlLoop>(m, "ControlLoop", "The real-time loop (control/control_loop.hpp).")
      .def(nb::init<const Robot&, CycleIK&, Plant&, LoopSettings, PlantSettings>(), nb::arg("robot"), nb::arg("ik"),
           nb::arg("plant"), nb::arg("settings"), nb::arg("plant_settings"), nb::keep_alive<1, 2>(),
           nb::keep_alive<1, 3>(), nb::keep_alive<1, 4>(),
           "Drives `plant` (SimulatedPlant or ExternalPlant) with `ik` (ModelCycleIK or ExactCycleIK), both kept "
           "alive by the loop; `robot` is the robot as its file gives it, for the exact model of the measured joints.")
      .def(
          "start",
          [](ControlLoop& l, InVector q, double plant_wait_s) {
            const double* q0 = joints_of(l.robot(), q);
            nb::gil_scoped_release release;  // an external plant may wait for its driver
            l.start(q0, plant_wait_s);
          },
          nb::arg("q0"), nb::arg("plant_wait_s") = ControlLoop::kDefaultPlantWait)
      .def("stop", &ControlLoop::stop, nb::call_guard<nb::gil_scoped_release>())
      .def("command", [](ControlLoop& l, InVector p, InVector t) { l.command(three(p, "position"), three(t, "tangent")); })
      .def(
          "set_waypoints",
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
             l.set_trajectory(MasterTrajectory::sinusoid(three(center, "center"), three(tangent, "tangent"),
                                                         three(direction, "direction"), amplitude, frequency,
                                                         duration));
           })
      .def("drain", &drain, "The telemetry records since the last drain: (n, itemsize) bytes (TELEMETRY_LAYOUT).")
      .def("feedback",
           [](const ControlLoop& l) {
             double f[3], sp[3];
             std::uint32_t safety = 0;
             l.feedback(f, sp, safety);
             return nb::make_tuple(nb::make_tuple(f[0], f[1], f[2]), nb::make_tuple(sp[0], sp[1], sp[2]), safety);
           })
      .def_prop_ro("plant", [](ControlLoop& l) -> Plant& { return l.plant(); }, nb::rv_policy::reference_internal)
      .def_prop_ro("plant_checks", &ControlLoop::plant_checks, nb::rv_policy::reference_internal)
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

  nb::class_<UdpMasterStats>(m, "UdpMasterStats")
      .def_ro("received", &UdpMasterStats::received)
      .def_ro("accepted", &UdpMasterStats::accepted)
      .def_ro("malformed", &UdpMasterStats::malformed)
      .def_ro("corrupted", &UdpMasterStats::corrupted)
      .def_ro("stale", &UdpMasterStats::stale)
      .def_ro("not_finite", &UdpMasterStats::not_finite)
      .def_ro("clutched", &UdpMasterStats::clutched)
      .def_ro("foreign_session", &UdpMasterStats::foreign_session)
      .def_ro("sessions", &UdpMasterStats::sessions)
      .def_ro("feedback_sent", &UdpMasterStats::feedback_sent);
  nb::class_<UdpMaster>(m, "UdpMaster")
      .def(nb::init<ControlLoop&, const std::string&, int, bool, double>(), nb::arg("loop"),
           nb::arg("address") = "127.0.0.1", nb::arg("port") = 0, nb::arg("allow_remote") = false,
           nb::arg("session_timeout_s") = 0.2, nb::keep_alive<1, 2>())
      .def_prop_ro("port", &UdpMaster::port)
      .def("start", &UdpMaster::start)
      .def("stop", &UdpMaster::stop, nb::call_guard<nb::gil_scoped_release>())
      .def("stats", &UdpMaster::stats);
}

void bind_planning(nb::module_& m) {
  nb::class_<FollowerSimulation>(m, "FollowerSimulation",
                                 "The loop's IK stage without a clock (control/command_follower.hpp): run() "
                                 "continues from where the last run ended, fork() copies the state.")
      .def(
          "__init__",
          [](FollowerSimulation* self, const Robot& robot, const LoopSettings& s, InVector q0) {
            new (self) FollowerSimulation(robot, s, joints_of(robot, q0));
          },
          nb::arg("robot"), nb::arg("settings"), nb::arg("q0"), nb::keep_alive<1, 2>(),
          "The exact IK's stage (ExactCycleIK) from desired joints q0.")
      .def(
          "__init__",
          [](FollowerSimulation* self, const TipModel& model, const LoopSettings& s, InVector q0) {
            new (self) FollowerSimulation(model, s, joints_of(model.robot(), q0));
          },
          nb::arg("model"), nb::arg("settings"), nb::arg("q0"), nb::keep_alive<1, 2>(),
          "The fitted model's stage (ModelCycleIK) from desired joints q0.")
      .def("warm_start",
           [](FollowerSimulation& s, InVector twist) { return s.warm_start(twists_of(s.robot(), twist)); },
           nb::arg("twist"))
      .def("run", &run_simulation, nb::arg("max_evaluations"), nb::arg("commands"),
           "One command a cycle (N x 6), cycle r within max_evaluations[r] (int32) evaluations: (N, itemsize) "
           "bytes (FOLLOW_RECORD_LAYOUT).")
      .def("fork", [](const FollowerSimulation& s) { return new FollowerSimulation(s); },
           nb::rv_policy::take_ownership, nb::keep_alive<0, 1>())
      .def_prop_ro("twist", [](const FollowerSimulation& s) { return optional_twists(s.twist(), s.robot()); });
  m.def(
      "solve_along_path",
      [](const Robot& robot, InMatrix q, std::optional<InVector> twist0) {
        require_columns(q, static_cast<size_t>(robot.num_joints()), "joint array");
        const double* tw = twist0 ? twists_of(robot, *twist0) : nullptr;
        std::vector<PathTip> out(q.shape(0));
        {
          nb::gil_scoped_release release;
          solve_along_path(robot, q.data(), q.shape(0), tw, out.data());
        }
        return record_bytes(out.data(), out.size());
      },
      nb::arg("robot"), nb::arg("q"), nb::arg("twist0").none() = nb::none(),
      "Exact tips of joint rows q on one branch (forward_kinematics.hpp): (N, itemsize) bytes (PATH_TIP_LAYOUT).");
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
      nb::arg("times"), nb::arg("positions"), nb::arg("tangents"), nb::arg("linear"), nb::arg("at"),
      "The scripted master's command at times `at`, as the loop samples it (control/trajectory.hpp).");
}

void bind_constants(nb::module_& m) {
  nb::dict flags, meanings;
  for (const SafetyFlagInfo& f : kSafetyFlags) {
    flags[f.name] = f.bit;
    meanings[f.name] = f.meaning;
  }
  m.attr("SAFETY_FLAGS") = flags;
  m.attr("SAFETY_MEANINGS") = meanings;
  m.attr("SAFETY_NO_COMMAND") = kSafetyNoCommand;
  m.attr("SAFETY_FAULTS") = kSafetyFaults;
  m.attr("SAFETY_PLANT_FAULTS") = kSafetyPlantFaults;
  m.attr("SAFETY_FOLLOWER_HOLDS") = kSafetyFollowerHolds;
  m.attr("SAFETY_HOLDS") = kSafetyHolds;
  m.attr("EXACT_LOOP_STABILITY_MARGIN") = ExactCycleIK::kLoopStabilityMargin;
  m.attr("TELEMETRY_LAYOUT") = telemetry_layout();
  m.attr("FOLLOW_RECORD_LAYOUT") = follow_record_layout();
  m.attr("PATH_TIP_LAYOUT") = path_tip_layout();
  m.attr("MAX_JOINTS") = kMaxJoints;
  m.attr("DEFAULT_PLANT_WAIT_S") = ControlLoop::kDefaultPlantWait;
  m.attr("MAX_TUBES") = kMaxTubes;
  nb::dict actuator_protocol, teleop_protocol;
  actuator_protocol["magic"] = actuator::kMagic;
  actuator_protocol["version"] = actuator::kVersion;
  actuator_protocol["type_state"] = actuator::kTypeState;
  actuator_protocol["type_command"] = actuator::kTypeCommand;
  actuator_protocol["packet_size"] = actuator::kPacketSize;
  actuator_protocol["max_joints"] = actuator::kMaxJointsInPacket;
  actuator_protocol["state_fault"] = actuator::kStateFault;
  actuator_protocol["command_hold"] = actuator::kCommandHold;
  m.attr("ACTUATOR_PROTOCOL") = actuator_protocol;
  teleop_protocol["magic"] = teleop::kMagic;
  teleop_protocol["version"] = teleop::kVersion;
  teleop_protocol["type_pose"] = teleop::kTypePose;
  teleop_protocol["type_feedback"] = teleop::kTypeFeedback;
  teleop_protocol["pose_size"] = teleop::kPoseSize;
  teleop_protocol["feedback_size"] = teleop::kFeedbackSize;
  m.attr("TELEOP_PROTOCOL") = teleop_protocol;
}

}  // namespace

void bind_control(nb::module_& m) {
  bind_settings(m);
  bind_strategies(m);
  bind_loop(m);
  bind_planning(m);
  bind_constants(m);
}

}  // namespace ctrkit::py
