// proxguard simulate --config FILE --scenario FILE [--baseline none|repulsive|full|ssm|full+ssm] [--seed N]
//                    [--set KEY=VALUE ...] [--json] [--trace FILE]
// proxguard simulate --monte-carlo N --seed S [--config FILE] [--scenario BASE] [--fast] [--jobs J]
//                    [--ranges default|wide|human|occluded] [--baselines LIST] [--json]   (J worker threads;
//                    the output does not depend on J; ranges: monte_carlo.hpp)
// proxguard simulate --monte-carlo N --seed S --trial K [--baseline B] [--trace FILE] [...]
//                    only trial K of that study, one baseline (diagnosis; one JSON record)
// The closed-loop simulator (lib/include/proxguard/sim/simulation.hpp): render -> classify ->
// control -> PXI trajectory generator, every frame period. Offline, single-threaded.
// JSON contract (stable; outside checks use it):
//   {"collisions","min_clearance_m","max_tilt_deg","return_error_deg","returned_s",
//    "vsj_alignment_deg_p50","cap_frames","ssm_stop_frames","ssm_scaled_frames","ssm_retreat_frames","frames",
//    "contact": null | {"t_s","link","capsule","point_m","normal","normal_speed_m_s",
//               "arm_speed_m_s","robot_mass_kg","body_region","body_mass_kg","reduced_mass_kg",
//               "energy_j","energy_limit_j","within_limit","vsj_alignment","vsj_compliance_m_per_n"}}
//    (vsj_alignment_deg_p50 is null when no cap frame had a V_obs'; returned_s, the time from which every
//    joint stays within 1 deg of the initial pose, is null when the arm is not back at the end).
// Monte Carlo (the study: lib/include/proxguard/sim/monte_carlo_study.hpp; the randomised
// ranges: monte_carlo.hpp; this file only prints it): N trials drawn from seed S, each run for
// the baselines (--baselines; default none, repulsive, full, ssm, full+ssm) on the identical trial; prints
//   {"study":{"ranges","seed","trials","draws","rejected_unobservable","rejected_unescapable",
//             "rejected_fixed_contact","return_time_s"},
//    "trials":[{single-run keys + "trial","seed","baseline", randomised parameters, "redraw",
//               "observable","escapable","warning_s","required_m","reach_m",
//               "escape_speed_m_per_s"}, ...],
//    "aggregate":{"none":{...},"repulsive":{...},...}}   (one per baseline)
// (default ranges: draws failing assess_avoidability() are redrawn, monte_carlo.hpp; the
// aggregate covers the kept trials; --ranges wide, human and occluded keep every first draw).
// Aggregate per baseline: collisions = total collision frames over the trials; min_clearance_m
// = worst (smallest); max_tilt_deg = worst (largest); return_error_deg = largest;
// vsj_alignment_deg_p50 = median of the trials' medians (null when no trial had one);
// cap_frames, frames = sums; collision_rate = fraction of trials with >= 1 collision frame;
// collision_trials; trials; min_clearance_m_p5/p50/p95 = percentiles (nearest rank) of the
// trials' minimum clearance; contacts, contacts_with_energy, contacts_within_limit, energy_j_p50/p95/max,
// normal_speed_m_s_p50/p95, robot_mass_kg_p50, vsj_alignment_p50 over the trials with a contact
// (null when there is nothing to aggregate).
#include <algorithm>
#include <array>
#include <atomic>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <functional>
#include <limits>
#include <memory>
#include <nlohmann/json.hpp>
#include <string>
#include <thread>
#include <tuple>
#include <utility>
#include <vector>

#include "cli.hpp"
#include "commands.hpp"
#include "proxguard/config/config.hpp"
#include "proxguard/core/error.hpp"
#include "proxguard/model/robot.hpp"
#include "proxguard/sim/monte_carlo.hpp"
#include "proxguard/sim/monte_carlo_study.hpp"
#include "proxguard/sim/scenario.hpp"
#include "proxguard/sim/simulation.hpp"
#include "tool_support.hpp"

namespace proxguard::tool {

namespace {

nlohmann::json nan_null(double v) { return std::isfinite(v) ? nlohmann::json(v) : nlohmann::json(nullptr); }

/// The first contact (null without one). Non-finite reals (no inertias; a rigid direction) are null.
nlohmann::json contact_json(const ContactMetrics& c) {
  if (!c.valid) return nullptr;
  nlohmann::json j;
  j["t_s"] = c.t_s;
  j["link"] = c.link;
  j["capsule"] = c.capsule;
  j["point_m"] = {c.point_m.x(), c.point_m.y(), c.point_m.z()};
  j["normal"] = {c.normal.x(), c.normal.y(), c.normal.z()};
  j["normal_speed_m_s"] = c.normal_speed_m_s;
  j["arm_speed_m_s"] = c.arm_speed_m_s;
  j["robot_mass_kg"] = nan_null(c.robot_mass_kg);  // null: unknown, or rigid (see "rigid")
  j["rigid"] = std::isinf(c.robot_mass_kg);        // no joint moves the point along n
  j["body_region"] = to_string(c.region);
  j["body_mass_kg"] = c.body_mass_kg;
  j["reduced_mass_kg"] = nan_null(c.reduced_mass_kg);
  j["energy_j"] = nan_null(c.energy_j);
  j["energy_limit_j"] = c.energy_limit_j;
  j["within_limit"] = c.energy_known ? nlohmann::json(c.within_limit) : nlohmann::json(nullptr);
  j["vsj_alignment"] = nan_null(c.vsj_alignment);
  j["vsj_compliance_m_per_n"] = nan_null(c.vsj_compliance_m_per_n);
  return j;
}

nlohmann::json result_json(const SimulationResult& r) {
  nlohmann::json j;
  j["collisions"] = r.collisions;
  j["min_clearance_m"] = r.min_clearance_m;
  j["max_tilt_deg"] = r.max_tilt_deg;
  j["return_error_deg"] = r.return_error_deg;
  if (std::isinf(r.returned_s)) {
    j["returned_s"] = nullptr;
  } else {
    j["returned_s"] = r.returned_s;
  }
  if (std::isnan(r.vsj_alignment_deg_p50)) {
    j["vsj_alignment_deg_p50"] = nullptr;
  } else {
    j["vsj_alignment_deg_p50"] = r.vsj_alignment_deg_p50;
  }
  j["cap_frames"] = r.cap_frames;
  j["ssm_stop_frames"] = r.ssm_stop_frames;
  j["ssm_scaled_frames"] = r.ssm_scaled_frames;
  j["ssm_retreat_frames"] = r.ssm_retreat_frames;
  j["frames"] = r.frames;
  j["contact"] = contact_json(r.contact);
  return j;
}

nlohmann::json vec_json(const Vec3& v) { return nlohmann::json::array({v.x(), v.y(), v.z()}); }

int write_trace(const std::string& trace_file, const std::vector<SimulationFrame>& trace) {
  std::ofstream out(trace_file);
  if (!out) {
    std::fprintf(stderr, "proxguard simulate: --trace %s: cannot write\n", trace_file.c_str());
    return 1;
  }
  out << "t_s,mode,status,clearance_m,tilt_deg,obstacle_points,theta_deg,theta_valid,flags,limit_scale";
  if (!trace.empty()) {
    for (Eigen::Index j = 0; j < trace.front().q.size(); ++j) out << ",q" << (j + 1) << "_rad";
  }
  out << "\n";
  for (const auto& f : trace) {
    out << f.t_s << ',' << to_string(f.mode) << ',' << to_string(f.status) << ',' << f.clearance_m << ','
        << f.tilt_deg << ',' << f.obstacle_points << ',' << f.theta_deg << ',' << (f.theta_valid ? 1 : 0)
        << ',' << f.flags << ',' << f.limit_scale;
    for (Eigen::Index j = 0; j < f.q.size(); ++j) out << ',' << f.q[j];
    out << "\n";
  }
  return 0;
}

/// J worker threads taking trial indices from a counter (J = 1: the calling thread only).
ParallelFor thread_pool(int jobs) {
  return [jobs](long n, const std::function<void(long)>& body) {
    std::atomic<long> next{0};
    auto worker = [&] {
      for (long i = next++; i < n; i = next++) body(i);
    };
    std::vector<std::thread> threads;
    for (int k = 1; k < jobs; ++k) threads.emplace_back(worker);
    worker();
    for (auto& th : threads) th.join();
  };
}

/// One trial's draw and one baseline's result as a JSON record. Not real-time safe.
nlohmann::json trial_record(const MonteCarloTrial& t, const SimulationResult& result, Baseline baseline) {
  nlohmann::json rec = result_json(result);
  rec["trial"] = t.trial;
  rec["seed"] = t.seed;
  rec["baseline"] = baseline_name(baseline);
  rec["shape"] = to_string(t.shape);
  rec["size_m"] = t.size_m;
  rec["target_link"] = t.target_link;
  rec["target_capsule"] = t.target_capsule;
  rec["target_m"] = vec_json(t.target_m);
  rec["start_m"] = vec_json(t.start_m);
  rec["approach_azimuth_deg"] = t.approach_azimuth_deg;
  rec["approach_elevation_deg"] = t.approach_elevation_deg;
  rec["start_distance_m"] = t.start_distance_m;
  rec["speed_m_per_s"] = t.speed_m_per_s;
  rec["wait_s"] = t.wait_s;
  rec["dwell_s"] = t.dwell_s;
  rec["noise_m"] = t.noise_m;
  rec["body_region"] = to_string(t.body_region);
  rec["duration_s"] = t.scenario.duration_s;
  rec["redraw"] = t.redraw;
  return rec;
}

nlohmann::json trial_json(const MonteCarloTrialOutcome& o, std::size_t b, Baseline baseline) {
  nlohmann::json rec = trial_record(o.trial, o.results[b], baseline);
  const Avoidability& av = o.avoidability;
  rec["observable"] = av.observable;
  rec["escapable"] = av.escapable;
  rec["warning_s"] = av.warning_s;
  rec["required_m"] = av.required_m;
  rec["reach_m"] = av.reach_m;
  rec["escape_speed_m_per_s"] = av.escape_speed_m_s;
  return rec;
}

nlohmann::json aggregate_json(const MonteCarloAggregate& g) {
  nlohmann::json a;
  a["collisions"] = g.collisions;
  a["min_clearance_m"] = nan_null(g.min_clearance_m);
  a["max_tilt_deg"] = g.max_tilt_deg;
  a["return_error_deg"] = g.return_error_deg;
  a["vsj_alignment_deg_p50"] = nan_null(g.vsj_alignment_deg_p50);
  a["cap_frames"] = g.cap_frames;
  a["frames"] = g.frames;
  a["trials"] = g.trials;
  a["collision_trials"] = g.collision_trials;
  a["collision_rate"] = g.collision_rate;
  if (g.trials > 0) {
    a["min_clearance_m_p5"] = g.min_clearance_m_p5;
    a["min_clearance_m_p50"] = g.min_clearance_m_p50;
    a["min_clearance_m_p95"] = g.min_clearance_m_p95;
  }
  a["contacts"] = g.contacts;
  a["contacts_with_energy"] = g.contacts_with_energy;
  a["contacts_within_limit"] = g.contacts_within_limit;
  a["energy_j_p50"] = nan_null(g.energy_j_p50);
  a["energy_j_p95"] = nan_null(g.energy_j_p95);
  a["energy_j_max"] = nan_null(g.energy_j_max);
  a["normal_speed_m_s_p50"] = nan_null(g.normal_speed_m_s_p50);
  a["normal_speed_m_s_p95"] = nan_null(g.normal_speed_m_s_p95);
  a["robot_mass_kg_p50"] = nan_null(g.robot_mass_kg_p50);
  a["vsj_alignment_p50"] = nan_null(g.vsj_alignment_p50);
  return a;
}

// --- shards: one JSON line per kept trial, exact (reals round-trip; non-finite as strings) ---

nlohmann::json exact(double v) {
  if (std::isnan(v)) return "nan";
  if (std::isinf(v)) return v > 0 ? "inf" : "-inf";
  return v;
}

double exact_real(const nlohmann::json& j, const char* key, const std::string& where) {
  const auto it = j.find(key);
  if (it == j.end()) throw InputError(where + ": missing \"" + key + "\"");
  if (it->is_number()) return it->get<double>();
  if (it->is_string()) {
    const auto t = it->get<std::string>();
    if (t == "nan") return std::numeric_limits<double>::quiet_NaN();
    if (t == "inf") return std::numeric_limits<double>::infinity();
    if (t == "-inf") return -std::numeric_limits<double>::infinity();
  }
  throw InputError(where + ": \"" + key + "\" must be a number, \"nan\", \"inf\" or \"-inf\"");
}

template <typename T>
T exact_int(const nlohmann::json& j, const char* key, const std::string& where) {
  const auto it = j.find(key);
  if (it == j.end() || !it->is_number_integer())
    throw InputError(where + ": \"" + key + "\" must be an integer");
  return it->get<T>();
}

Vec3 exact_vec(const nlohmann::json& j, const char* key, const std::string& where) {
  const auto it = j.find(key);
  if (it == j.end() || !it->is_array() || it->size() != 3)
    throw InputError(where + ": \"" + key + "\" must be [x, y, z]");
  Vec3 v;
  for (int a = 0; a < 3; ++a) {
    const auto& x = (*it)[static_cast<std::size_t>(a)];
    if (!x.is_number()) throw InputError(where + ": \"" + key + "\" must hold numbers");
    v[a] = x.get<double>();
  }
  return v;
}

/// A contact as exact reals (null without one).
nlohmann::json shard_contact(const ContactMetrics& c) {
  if (!c.valid) return nullptr;
  return {{"t_s", exact(c.t_s)},
          {"obstacle", c.obstacle},
          {"capsule", c.capsule},
          {"link", c.link},
          {"point_m", vec_json(c.point_m)},
          {"normal", vec_json(c.normal)},
          {"normal_speed_m_s", exact(c.normal_speed_m_s)},
          {"arm_speed_m_s", exact(c.arm_speed_m_s)},
          {"robot_mass_kg", exact(c.robot_mass_kg)},
          {"region", static_cast<int>(c.region)},
          {"body_mass_kg", exact(c.body_mass_kg)},
          {"reduced_mass_kg", exact(c.reduced_mass_kg)},
          {"energy_j", exact(c.energy_j)},
          {"energy_limit_j", exact(c.energy_limit_j)},
          {"within_limit", c.within_limit},
          {"energy_known", c.energy_known},
          {"vsj_alignment", exact(c.vsj_alignment)},
          {"vsj_compliance_m_per_n", exact(c.vsj_compliance_m_per_n)}};
}

int region_index(const nlohmann::json& j, const char* key, const std::string& where) {
  const int r = exact_int<int>(j, key, where);
  if (r < 0 || r >= kNumBodyRegions)
    throw InputError(where + ": \"" + key + "\" must be 0.." + std::to_string(kNumBodyRegions - 1));
  return r;
}

ContactMetrics contact_from_json(const nlohmann::json& r, const std::string& where) {
  ContactMetrics c;
  const auto it = r.find("contact");
  if (it == r.end()) throw InputError(where + ": missing \"contact\"");
  if (it->is_null()) return c;
  const nlohmann::json& j = *it;
  if (!j.is_object()) throw InputError(where + ": \"contact\" must be an object or null");
  c.valid = true;
  c.t_s = exact_real(j, "t_s", where);
  c.obstacle = exact_int<int>(j, "obstacle", where);
  c.capsule = exact_int<int>(j, "capsule", where);
  c.link = exact_int<int>(j, "link", where);
  c.point_m = exact_vec(j, "point_m", where);
  c.normal = exact_vec(j, "normal", where);
  c.normal_speed_m_s = exact_real(j, "normal_speed_m_s", where);
  c.arm_speed_m_s = exact_real(j, "arm_speed_m_s", where);
  c.robot_mass_kg = exact_real(j, "robot_mass_kg", where);
  c.region = static_cast<BodyRegion>(region_index(j, "region", where));
  c.body_mass_kg = exact_real(j, "body_mass_kg", where);
  c.reduced_mass_kg = exact_real(j, "reduced_mass_kg", where);
  c.energy_j = exact_real(j, "energy_j", where);
  c.energy_limit_j = exact_real(j, "energy_limit_j", where);
  if (!j.contains("within_limit") || !j["within_limit"].is_boolean())
    throw InputError(where + ": \"within_limit\" must be a boolean");
  c.within_limit = j["within_limit"].get<bool>();
  if (!j.contains("energy_known") || !j["energy_known"].is_boolean())
    throw InputError(where + ": \"energy_known\" must be a boolean");
  c.energy_known = j["energy_known"].get<bool>();
  c.vsj_alignment = exact_real(j, "vsj_alignment", where);
  c.vsj_compliance_m_per_n = exact_real(j, "vsj_compliance_m_per_n", where);
  return c;
}

nlohmann::json shard_line(const MonteCarloTrialOutcome& o) {
  const MonteCarloTrial& t = o.trial;
  nlohmann::json d;
  d["trial"] = t.trial;
  d["seed"] = t.seed;
  d["shape"] = static_cast<int>(t.shape);
  d["size_m"] = exact(t.size_m);
  d["target_capsule"] = t.target_capsule;
  d["target_link"] = t.target_link;
  d["target_m"] = vec_json(t.target_m);
  d["start_m"] = vec_json(t.start_m);
  d["approach_azimuth_deg"] = exact(t.approach_azimuth_deg);
  d["approach_elevation_deg"] = exact(t.approach_elevation_deg);
  d["start_distance_m"] = exact(t.start_distance_m);
  d["speed_m_per_s"] = exact(t.speed_m_per_s);
  d["wait_s"] = exact(t.wait_s);
  d["dwell_s"] = exact(t.dwell_s);
  d["noise_m"] = exact(t.noise_m);
  d["body_region"] = static_cast<int>(t.body_region);
  d["arrive_s"] = exact(t.arrive_s);
  d["inscribed_m"] = exact(t.inscribed_m);
  d["redraw"] = t.redraw;
  d["duration_s"] = exact(t.scenario.duration_s);
  const Avoidability& av = o.avoidability;
  nlohmann::json a;
  a["observable"] = av.observable;
  a["escapable"] = av.escapable;
  a["warning_s"] = exact(av.warning_s);
  a["required_m"] = exact(av.required_m);
  a["reach_m"] = exact(av.reach_m);
  a["escape_speed_m_s"] = exact(av.escape_speed_m_s);
  nlohmann::json results = nlohmann::json::array();
  for (const auto& r : o.results) {
    results.push_back({{"collisions", r.collisions},
                       {"min_clearance_m", exact(r.min_clearance_m)},
                       {"max_tilt_deg", exact(r.max_tilt_deg)},
                       {"return_error_deg", exact(r.return_error_deg)},
                       {"vsj_alignment_deg_p50", exact(r.vsj_alignment_deg_p50)},
                       {"cap_frames", r.cap_frames},
                       {"frames", r.frames},
                       {"first_cap_s", exact(r.first_cap_s)},
                       {"first_collision_s", exact(r.first_collision_s)},
                       {"returned_s", exact(r.returned_s)},
                       {"ssm_stop_frames", r.ssm_stop_frames},
                       {"ssm_scaled_frames", r.ssm_scaled_frames},
                       {"ssm_retreat_frames", r.ssm_retreat_frames},
                       {"contact", shard_contact(r.contact)}});
  }
  return {{"draw", d},
          {"avoidability", a},
          {"rejected", {o.rejected_unobservable, o.rejected_unescapable, o.rejected_fixed_contact}},
          {"results", results}};
}

MonteCarloTrialOutcome outcome_from_line(const nlohmann::json& j, std::size_t baselines,
                                         const std::string& where) {
  MonteCarloTrialOutcome o;
  o.results.resize(baselines);
  const auto member = [&](const char* key) -> const nlohmann::json& {
    const auto it = j.find(key);
    if (it == j.end() || it->is_null()) throw InputError(where + ": missing \"" + key + "\"");
    return *it;
  };
  const auto& d = member("draw");
  const auto& a = member("avoidability");
  const auto& rej = member("rejected");
  const auto& results = member("results");
  MonteCarloTrial& t = o.trial;
  t.trial = exact_int<int>(d, "trial", where);
  t.seed = exact_int<std::uint64_t>(d, "seed", where);
  const int shape = exact_int<int>(d, "shape", where);
  if (shape < 0 || shape > 2) throw InputError(where + ": \"shape\" must be 0, 1 or 2");
  t.shape = static_cast<ObstacleShape>(shape);
  t.size_m = exact_real(d, "size_m", where);
  t.target_capsule = exact_int<int>(d, "target_capsule", where);
  t.target_link = exact_int<int>(d, "target_link", where);
  t.target_m = exact_vec(d, "target_m", where);
  t.start_m = exact_vec(d, "start_m", where);
  t.approach_azimuth_deg = exact_real(d, "approach_azimuth_deg", where);
  t.approach_elevation_deg = exact_real(d, "approach_elevation_deg", where);
  t.start_distance_m = exact_real(d, "start_distance_m", where);
  t.speed_m_per_s = exact_real(d, "speed_m_per_s", where);
  t.wait_s = exact_real(d, "wait_s", where);
  t.dwell_s = exact_real(d, "dwell_s", where);
  t.noise_m = exact_real(d, "noise_m", where);
  t.body_region = static_cast<BodyRegion>(region_index(d, "body_region", where));
  t.arrive_s = exact_real(d, "arrive_s", where);
  t.inscribed_m = exact_real(d, "inscribed_m", where);
  t.redraw = exact_int<int>(d, "redraw", where);
  t.scenario.duration_s = exact_real(d, "duration_s", where);
  if (!a.is_object() || !a.contains("observable") || !a["observable"].is_boolean() ||
      !a.contains("escapable") || !a["escapable"].is_boolean())
    throw InputError(where + ": \"avoidability\" must hold booleans observable and escapable");
  o.avoidability.observable = a["observable"].get<bool>();
  o.avoidability.escapable = a["escapable"].get<bool>();
  o.avoidability.warning_s = exact_real(a, "warning_s", where);
  o.avoidability.required_m = exact_real(a, "required_m", where);
  o.avoidability.reach_m = exact_real(a, "reach_m", where);
  o.avoidability.escape_speed_m_s = exact_real(a, "escape_speed_m_s", where);
  if (!rej.is_array() || rej.size() != 3) throw InputError(where + ": \"rejected\" must be [u, e, f]");
  for (const auto& x : rej)
    if (!x.is_number_integer()) throw InputError(where + ": \"rejected\" must hold integers");
  o.rejected_unobservable = rej[0].get<int>();
  o.rejected_unescapable = rej[1].get<int>();
  o.rejected_fixed_contact = rej[2].get<int>();
  if (!results.is_array() || results.size() != o.results.size())
    throw InputError(where + ": \"results\" must hold " + std::to_string(o.results.size()) + " baselines");
  for (std::size_t b = 0; b < o.results.size(); ++b) {
    const auto& r = results[b];
    SimulationResult& x = o.results[b];
    x.collisions = exact_int<int>(r, "collisions", where);
    x.min_clearance_m = exact_real(r, "min_clearance_m", where);
    x.max_tilt_deg = exact_real(r, "max_tilt_deg", where);
    x.return_error_deg = exact_real(r, "return_error_deg", where);
    x.vsj_alignment_deg_p50 = exact_real(r, "vsj_alignment_deg_p50", where);
    x.cap_frames = exact_int<int>(r, "cap_frames", where);
    x.frames = exact_int<int>(r, "frames", where);
    x.first_cap_s = exact_real(r, "first_cap_s", where);
    x.first_collision_s = exact_real(r, "first_collision_s", where);
    x.returned_s = exact_real(r, "returned_s", where);
    x.ssm_stop_frames = exact_int<int>(r, "ssm_stop_frames", where);
    x.ssm_scaled_frames = exact_int<int>(r, "ssm_scaled_frames", where);
    x.ssm_retreat_frames = exact_int<int>(r, "ssm_retreat_frames", where);
    x.contact = contact_from_json(r, where);
  }
  return o;
}

/// --shard I/K: a header line, then one line per trial of the shard.
void print_shard(const MonteCarloStudyResult& r) {
  nlohmann::json head;
  head["shard"] = {{"index", r.shard_index}, {"count", r.shard_count}};
  nlohmann::json baselines = nlohmann::json::array();
  for (const Baseline b : r.baselines) baselines.push_back(baseline_name(b));
  head["study"] = {{"ranges", r.ranges},     {"reject_unavoidable", r.reject_unavoidable},
                   {"baselines", baselines}, {"seed", r.seed},
                   {"trials", r.trials},     {"return_time_s", exact(r.return_time_s)}};
  std::printf("%s\n", head.dump().c_str());
  for (const auto& o : r.outcomes) std::printf("%s\n", shard_line(o).dump().c_str());
}

/// A shard file written by print_shard. Throws InputError naming the file and line.
MonteCarloStudyResult read_shard(const std::string& file) {
  std::ifstream in(file);
  if (!in) throw InputError(file + ": cannot read");
  MonteCarloStudyResult r;
  std::string line;
  long n = 0;
  while (std::getline(in, line)) {
    ++n;
    const std::string where = file + ":" + std::to_string(n);
    const auto j = nlohmann::json::parse(line, nullptr, false);
    if (j.is_discarded() || !j.is_object()) throw InputError(where + ": not a JSON object");
    if (n == 1) {
      if (!j.contains("shard") || !j.contains("study"))
        throw InputError(where + ": not a shard header (proxguard simulate --monte-carlo N --shard I/K)");
      const auto& sh = j["shard"];
      const auto& st = j["study"];
      r.shard_index = exact_int<long>(sh, "index", where);
      r.shard_count = exact_int<long>(sh, "count", where);
      r.seed = exact_int<std::uint64_t>(st, "seed", where);
      r.trials = exact_int<long>(st, "trials", where);
      if (!st.contains("ranges") || !st["ranges"].is_string() ||
          !monte_carlo_ranges(st["ranges"].get<std::string>()))
        throw InputError(where + ": \"ranges\" must be default, wide, human or occluded");
      r.ranges = st["ranges"].get<std::string>();
      if (!st.contains("reject_unavoidable") || !st["reject_unavoidable"].is_boolean())
        throw InputError(where + ": \"reject_unavoidable\" must be a boolean");
      r.reject_unavoidable = st["reject_unavoidable"].get<bool>();
      if (!st.contains("baselines") || !st["baselines"].is_array() || st["baselines"].empty())
        throw InputError(where + ": \"baselines\" must be a non-empty list");
      for (const auto& b : st["baselines"]) {
        const auto parsed = b.is_string() ? parse_baseline(b.get<std::string>()) : std::nullopt;
        if (!parsed) throw InputError(where + ": \"baselines\": unknown baseline " + b.dump());
        if (std::find(r.baselines.begin(), r.baselines.end(), *parsed) != r.baselines.end())
          throw InputError(where + ": \"baselines\": " + b.dump() + " given twice");
        r.baselines.push_back(*parsed);
      }
      if (r.baselines.front() != Baseline::kNone)
        throw InputError(where + ": \"baselines\" must start with \"none\"");
      if (monte_carlo_ranges(r.ranges)->reject_unavoidable != r.reject_unavoidable)
        throw InputError(where + ": \"reject_unavoidable\" contradicts ranges " + r.ranges);
      r.return_time_s = exact_real(st, "return_time_s", where);
      continue;
    }
    r.outcomes.push_back(outcome_from_line(j, r.baselines.size(), where));
  }
  if (n == 0) throw InputError(file + ": empty (not a shard)");
  return r;
}

void print_study(const MonteCarloStudyResult& r, bool json) {
  if (json) {
    nlohmann::json trials = nlohmann::json::array();
    for (const auto& o : r.outcomes) {
      for (std::size_t b = 0; b < r.baselines.size(); ++b) trials.push_back(trial_json(o, b, r.baselines[b]));
    }
    nlohmann::json aggregate;
    for (std::size_t b = 0; b < r.baselines.size(); ++b)
      aggregate[baseline_name(r.baselines[b])] = aggregate_json(r.aggregate[b]);
    nlohmann::json study;
    study["ranges"] = r.ranges;
    study["seed"] = r.seed;
    study["trials"] = r.trials;
    study["draws"] = r.draws;
    study["rejected_unobservable"] = r.rejected_unobservable;
    study["rejected_unescapable"] = r.rejected_unescapable;
    study["rejected_fixed_contact"] = r.rejected_fixed_contact;
    study["return_time_s"] = r.return_time_s;
    nlohmann::json out;
    out["study"] = study;
    out["trials"] = trials;
    out["aggregate"] = aggregate;
    std::printf("%s\n", out.dump().c_str());
    return;
  }
  std::printf("%ld trials (%ld draws; rejected: %d unobservable, %d unescapable, %d fixed contact)\n",
              r.trials, r.draws, r.rejected_unobservable, r.rejected_unescapable, r.rejected_fixed_contact);
  std::printf("%-10s %8s %10s %14s %12s %12s %9s %10s %10s %8s\n", "baseline", "trials", "coll.rate",
              "min clear. m", "max tilt", "max return", "contacts", "E p50 J", "E p95 J", "in limit");
  for (std::size_t b = 0; b < r.baselines.size(); ++b) {
    const MonteCarloAggregate& a = r.aggregate[b];
    std::printf("%-10s %8ld %10.3f %14.4f %12.3f %12.3f %9d %10.4f %10.4f %8d\n",
                baseline_name(r.baselines[b]), a.trials, a.collision_rate,
                std::isnan(a.min_clearance_m) ? 0.0 : a.min_clearance_m, a.max_tilt_deg, a.return_error_deg,
                a.contacts, a.energy_j_p50, a.energy_j_p95, a.contacts_within_limit);
  }
}

/// --monte-carlo N --trial K: one trial of the study, one baseline, one JSON record.
int print_single_trial(const MonteCarloStudyOptions& study, long trial, Baseline baseline,
                       const std::string& trace_file) {
  std::vector<SimulationFrame> trace;
  const MonteCarloSingleRun run =
      run_monte_carlo_single_trial(study, trial, baseline, trace_file.empty() ? nullptr : &trace);
  if (!trace_file.empty() && write_trace(trace_file, trace) != 0) return 1;
  const nlohmann::json rec = trial_record(run.trial, run.result, baseline);
  std::printf("%s\n", rec.dump().c_str());
  return 0;
}

struct SimulateOptions {
  std::string config_file, scenario_file, trace_file;
  Baseline baseline = Baseline::kFull;
  std::uint64_t seed = 1;
  bool json = false;
  bool fast = false;
  std::vector<Override> overrides;
  long monte_carlo = 0;
  long only_trial = -1;
  MonteCarloRanges ranges = kMonteCarloRanges;
  std::vector<Baseline> baselines{kStudyBaselines.begin(), kStudyBaselines.end()};
  bool baselines_given = false;
  int jobs = 1;
  std::string shard;  ///< "I/K" (empty: the whole study)
};

/// "I/K" with 0 <= I < K -> (I, K); UsageError otherwise.
std::pair<long, long> parse_shard(const std::string& text) {
  const auto slash = text.find('/');
  const auto bad = [&] {
    return cli::UsageError("--shard " + text + ": must be I/K with 0 <= I < K, e.g. 0/4");
  };
  if (slash == std::string::npos || slash == 0 || slash + 1 >= text.size()) throw bad();
  long i = 0, k = 0;
  try {
    std::size_t used = 0;
    i = std::stol(text.substr(0, slash), &used);
    if (used != slash) throw bad();
    k = std::stol(text.substr(slash + 1), &used);
    if (used != text.size() - slash - 1) throw bad();
  } catch (const std::logic_error&) {
    throw bad();
  }
  if (k < 1 || i < 0 || i >= k) throw bad();
  return {i, k};
}

int run_simulate(const SimulateOptions& o) {
  const std::string& config_file = o.config_file;
  const std::string& scenario_file = o.scenario_file;
  const std::string& trace_file = o.trace_file;
  const long monte_carlo = o.monte_carlo;
  const long only_trial = o.only_trial;
  if (monte_carlo > 0) {
    if (!trace_file.empty() && only_trial < 0) {
      throw cli::UsageError("--trace is for single runs (--monte-carlo with --trial K)");
    }
    if (only_trial >= monte_carlo) {
      throw cli::UsageError("--trial " + std::to_string(only_trial) + ": must be below --monte-carlo " +
                            std::to_string(monte_carlo));
    }
    MonteCarloStudyOptions study;
    if (!o.shard.empty()) {
      if (only_trial >= 0) throw cli::UsageError("--shard and --trial exclude each other");
      std::tie(study.shard_index, study.shard_count) = parse_shard(o.shard);
    }
    study.trials = monte_carlo;
    study.seed = o.seed;
    if (!config_file.empty()) study.config_file = config_file;
    if (!scenario_file.empty()) study.scenario_file = scenario_file;
    study.overrides = o.overrides;
    study.fast = o.fast;
    study.ranges = o.ranges;
    study.baselines = o.baselines;
    study.parallel_for = thread_pool(o.jobs);
    if (o.baselines_given && only_trial >= 0)
      throw cli::UsageError("--baselines is for the study; --trial K runs the one --baseline");
    try {
      if (only_trial >= 0) return print_single_trial(study, only_trial, o.baseline, trace_file);
      if (!o.shard.empty()) {
        print_shard(run_monte_carlo_study(study));
        return 0;
      }
      print_study(run_monte_carlo_study(study), o.json);
      return 0;
    } catch (const Error& e) {
      std::fprintf(stderr, "proxguard simulate: %s\n", e.what());
      return 1;
    }
  }
  if (!o.shard.empty()) throw cli::UsageError("--shard needs --monte-carlo N");
  if (o.baselines_given)
    throw cli::UsageError("--baselines needs --monte-carlo N (a single run takes --baseline)");
  if (config_file.empty() || scenario_file.empty()) {
    throw cli::UsageError("--config FILE and --scenario FILE are required (without --monte-carlo)");
  }
  std::vector<SimulationFrame> trace;
  SimulationResult r;
  try {
    r = simulate_files(config_file, scenario_file, o.baseline, o.seed, o.overrides,
                       trace_file.empty() ? nullptr : &trace, o.fast);
  } catch (const Error& e) {
    std::fprintf(stderr, "proxguard simulate: %s\n", e.what());
    return 1;
  }
  if (!trace_file.empty() && write_trace(trace_file, trace) != 0) return 1;
  if (o.json) {
    std::printf("%s\n", result_json(r).dump().c_str());
  } else {
    std::printf("collisions            %d frames\n", r.collisions);
    std::printf("min clearance         %.4f m\n", r.min_clearance_m);
    std::printf("max glass tilt        %.4f deg\n", r.max_tilt_deg);
    std::printf("return error          %.4f deg\n", r.return_error_deg);
    std::printf("VSJ alignment (p50)   %.2f deg\n", r.vsj_alignment_deg_p50);
    std::printf("cap frames            %d of %d\n", r.cap_frames, r.frames);
    if (r.contact.valid) {
      const ContactMetrics& c = r.contact;
      std::printf("first contact         t = %.3f s, link %d, %s, normal speed %.3f m/s\n", c.t_s, c.link,
                  to_string(c.region), c.normal_speed_m_s);
      if (c.energy_known) {
        std::printf("contact energy        %.4f J (limit %.4f J: %s), arm mass %.3f kg along the normal\n",
                    c.energy_j, c.energy_limit_j, c.within_limit ? "within" : "ABOVE", c.robot_mass_kg);
      } else {
        std::printf("contact energy        unknown (the robot description has no link inertias)\n");
      }
    }
  }
  return 0;
}

}  // namespace

Command add_simulate_command(CLI::App& parent) {
  auto o = std::make_shared<SimulateOptions>();
  CLI::App* app =
      parent.add_subcommand("simulate", "the closed-loop simulator; --monte-carlo N: the randomised study");
  cli::add_config(*app, o->config_file, "configuration (with --monte-carlo default config/proxguard.yaml)");
  app->add_option("--scenario", o->scenario_file,
                  "scenario (with --monte-carlo the base scenario, default config/scenarios/paper-demo.yaml)")
      ->type_name("FILE");
  app->add_option_function<std::string>(
         "--baseline",
         [o](const std::string& b) {
           o->baseline = b == "none"        ? Baseline::kNone
                         : b == "repulsive" ? Baseline::kRepulsive
                         : b == "ssm"       ? Baseline::kSsm
                         : b == "full+ssm"  ? Baseline::kFullSsm
                                            : Baseline::kFull;
         },
         "none: no avoidance; repulsive: no preparatory term; full (default): both; ssm: the "
         "speed-and-separation supervisor alone; full+ssm: full with the supervisor")
      ->check(cli::one_of({"none", "repulsive", "full", "ssm", "full+ssm"}));
  app->add_option("--seed", o->seed, "random seed (sensor noise; the study's trials)")
      ->check(cli::integer(0, std::numeric_limits<long long>::max(), "a non-negative integer"));
  cli::add_set(*app, o->overrides);
  cli::add_json(*app, o->json);
  app->add_option("--trace", o->trace_file,
                  "write one CSV row per frame (t, mode, clearance, tilt, theta, flags, joints)")
      ->type_name("FILE.csv");
  app->add_flag("--fast", o->fast, "render at the decimated resolution (paper camera model only)");
  app->add_option("--monte-carlo", o->monte_carlo,
                  "run N randomised trials, each for the baselines (--baselines)")
      ->type_name("N")
      ->check(cli::integer(1, 1000000));
  app->add_option("--trial", o->only_trial, "with --monte-carlo: run only trial K of the study, one baseline")
      ->type_name("K")
      ->check(cli::integer(0, std::numeric_limits<long>::max(), "a non-negative integer"));
  app->add_option_function<std::string>(
         "--ranges", [o](const std::string& r) { o->ranges = *monte_carlo_ranges(r); },
         "the study's parameter ranges (lib/include/proxguard/sim/monte_carlo.hpp): default, wide "
         "(every first draw), human (speeds up to 2.0 m/s, every first draw), occluded (from behind the "
         "arm as the first sensor sees it, every first draw)")
      ->check(cli::one_of({"default", "wide", "human", "occluded"}));
  app->add_option_function<std::string>(
         "--baselines",
         [o](const std::string& list) {
           std::vector<Baseline> b{Baseline::kNone};
           std::size_t start = 0;
           while (start <= list.size()) {
             const std::size_t comma = std::min(list.find(',', start), list.size());
             const std::string name = list.substr(start, comma - start);
             const auto parsed = parse_baseline(name);
             if (!parsed) throw cli::UsageError("--baselines: unknown baseline '" + name + "'");
             if (std::find(b.begin(), b.end(), *parsed) == b.end()) b.push_back(*parsed);
             start = comma + 1;
           }
           o->baselines = b;
           o->baselines_given = true;
         },
         "with --monte-carlo: the baselines every trial runs, comma-separated (none always runs "
         "first; default none,repulsive,full,ssm,full+ssm)")
      ->type_name("LIST");
  app->add_option("--jobs", o->jobs, "worker threads of the study (the output does not depend on J)")
      ->type_name("J")
      ->check(cli::integer(1, 64));
  app->add_option(
         "--shard", o->shard,
         "with --monte-carlo: run only shard I of K (trials i with i mod K = I) and print it as JSON "
         "lines for `proxguard study merge`")
      ->type_name("I/K");
  app->footer("Monte Carlo ranges: lib/include/proxguard/sim/monte_carlo.hpp, docs/evaluation.md.");
  return {app, [o] { return run_simulate(*o); }};
}

Command add_study_command(CLI::App& parent) {
  auto files = std::make_shared<std::vector<std::string>>();
  auto json = std::make_shared<bool>(false);
  CLI::App* app = parent.add_subcommand("study", "Monte Carlo study tools");
  CLI::App* merge = app->add_subcommand(
      "merge",
      "combine the K shard files of `simulate --monte-carlo N --shard I/K` into the study of one run");
  merge->add_option("files", *files, "the shard files, one per shard, any order")
      ->required()
      ->type_name("FILE");
  cli::add_json(*merge, *json);
  app->require_subcommand(1);
  return {app, [files, json] {
            try {
              std::vector<MonteCarloStudyResult> shards;
              for (const auto& f : *files) shards.push_back(read_shard(f));
              print_study(merge_monte_carlo_shards(std::move(shards)), *json);
              return 0;
            } catch (const Error& e) {
              std::fprintf(stderr, "proxguard study merge: %s\n", e.what());
              return 1;
            }
          }};
}

}  // namespace proxguard::tool
