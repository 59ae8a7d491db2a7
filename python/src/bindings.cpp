// hetuav._core: core in-process for Python (pybind11). The request-level functions take and
// return the same JSON as the HTTP routes (through the api mapping, so their answers equal the
// service's and `hetuav precode`'s); Env is the episode environment with NumPy observations.
// The GIL is released while a precoder solves or a policy infers. Contract violations raise
// ValueError naming the argument (api::ApiError's JSON pointer included).
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <filesystem>
#include <map>
#include <memory>
#include <mutex>
#include <string>
#include <vector>

#include "hetuav/api/errors.hpp"
#include "hetuav/api/json_reader.hpp"
#include "hetuav/api/plan_json.hpp"
#include "hetuav/api/precode_json.hpp"
#include "hetuav/api/scenario_json.hpp"
#include "hetuav/planning/environment.hpp"
#include "hetuav/planning/expert.hpp"
#include "hetuav/planning/sca_planner.hpp"
#include "hetuav/policy/observation.hpp"
#include "hetuav/policy/safe_actions.hpp"
#include "hetuav/precoding/baselines.hpp"
#include "hetuav/runtime/process_tuning.hpp"

#ifndef HETUAV_SCENARIOS_DIR
#define HETUAV_SCENARIOS_DIR ""
#endif

namespace py = pybind11;
using nlohmann::json;

namespace {

// A request as JSON text (the Python side serialises its dict with json.dumps).
json parse_request(const std::string& text) {
  try {
    return hetuav::api::parse_json(text);
  } catch (const hetuav::api::ApiError& e) {
    throw py::value_error(std::string("request: ") + e.what());
  }
}

// Runs `f`, turning a request's ApiError into ValueError with its code and pointer.
template <class F>
std::string answer(F&& f) {
  try {
    return hetuav::api::json_text(f());
  } catch (const hetuav::api::ApiError& e) {
    throw py::value_error(std::string(hetuav::api::error_info(e.code()).code) +
                          (e.pointer().empty() ? "" : " at " + e.pointer()) + ": " + e.detail());
  }
}

std::string precode(const std::string& request) {
  const json j = parse_request(request);
  return answer([&] {
    const hetuav::api::PrecodeRequest req = hetuav::api::parse_precode_request(j);
    const auto precoder = hetuav::make_precoder(req.method, req.options);
    hetuav::PrecodeReport rep;
    {
      py::gil_scoped_release free;
      rep = precoder->precode(req.problem, req.warm_start ? &*req.warm_start : nullptr);
    }
    return hetuav::api::precode_response(req, rep);
  });
}

std::string evaluate(const std::string& request) {
  const json j = parse_request(request);
  return answer(
      [&] { return hetuav::api::evaluate_response(hetuav::api::parse_evaluate_request(j)); });
}

// Loaded policy directories, kept for the process (a directory is read once).
const hetuav::api::PolicyRegistry& registry(const std::string& dir) {
  static std::mutex mu;
  static std::map<std::string, std::unique_ptr<hetuav::api::PolicyRegistry>> loaded;
  std::lock_guard lock(mu);
  auto& slot = loaded[std::filesystem::absolute(dir).lexically_normal().string()];
  if (!slot) {
    if (!std::filesystem::is_directory(dir))
      throw py::value_error("policies_dir: '" + dir + "' is not a directory");
    slot =
        std::make_unique<hetuav::api::PolicyRegistry>(hetuav::api::PolicyRegistry::load_dir(dir));
  }
  return *slot;
}

std::string plan(const std::string& request, const std::string& policies_dir) {
  const json j = parse_request(request);
  const auto& reg = registry(policies_dir);
  return answer([&] {
    const hetuav::api::PlanRequest req = hetuav::api::parse_plan_request(j);
    py::gil_scoped_release free;
    return hetuav::api::plan(reg, req);
  });
}

hetuav::Scenario load_scenario(const std::string& name, const std::string& scenarios_dir) {
  try {
    return hetuav::api::resolve_scenario(
        name, std::filesystem::path(scenarios_dir.empty() ? HETUAV_SCENARIOS_DIR : scenarios_dir));
  } catch (const std::exception& e) {
    throw py::value_error(std::string("scenario: ") + e.what());
  }
}

std::string scenario_json(const std::string& name, const std::string& scenarios_dir) {
  return hetuav::api::json_text(hetuav::api::scenario_to_json(load_scenario(name, scenarios_dir)));
}

// The episode environment: one agent per UAV, observations are the UAVs' entity tokens.
class Env {
 public:
  Env(const std::string& scenario, const std::string& precoder, int slots, int max_iterations,
      std::optional<double> deadline_ms, const std::string& scenarios_dir,
      const std::string& observation)
      : sc_(load_scenario(scenario, scenarios_dir)) {
    const auto version = hetuav::TokenLayout::version_named(observation);
    if (!version)
      throw py::value_error("observation: '" + observation +
                            "' is not hetuav-tokens-v1 or hetuav-tokens-v2");
    layout_ = hetuav::TokenLayout::of(*version, sc_.params);
    if (!hetuav::is_precoder_method(precoder))
      throw py::value_error("precoder: '" + precoder + "' is not one of s2dc, mrt, zf, direct");
    if (slots < 0) throw py::value_error("slots: must be >= 0 (0: the scenario's)");
    if (max_iterations < 1) throw py::value_error("max_iterations: must be >= 1");
    if (slots > 0) sc_.params.slots = slots;
    hetuav::MethodOptions mo;
    mo.max_iterations = max_iterations;
    mo.deadline_ms = deadline_ms;
    env_ = std::make_unique<hetuav::Environment>(
        sc_, std::shared_ptr<hetuav::Precoder>(hetuav::make_precoder(precoder, mo)));
  }

  int uavs() const { return static_cast<int>(sc_.uavs.size()); }
  int actions() const { return env_->action_space().size(); }
  int slots() const { return sc_.params.slots; }
  int tokens() const { return uavs() + static_cast<int>(sc_.gts.size() + sc_.eves.size()); }
  int features() const { return layout_.features(); }
  std::string scenario_text() const {
    return hetuav::api::json_text(hetuav::api::scenario_to_json(sc_));
  }

  py::list reset(std::uint64_t seed) {
    {
      std::lock_guard lock(mu_);
      env_->reset(seed);
    }
    return observations();
  }

  // (observations, rewards, done, infos): infos[k] with the slot's energy_j, the UAV's share
  // of the secrecy sum, out_of_area, collision, and the admissible-action mask of the next slot.
  py::tuple step(const std::vector<int>& actions) {
    hetuav::StepResult r;
    try {
      py::gil_scoped_release free;
      // The GIL is free while the slot is precoded: another thread may step another Env, and
      // this lock keeps a second thread off this one.
      std::lock_guard lock(mu_);
      r = env_->step(actions);
    } catch (const std::invalid_argument& e) {
      throw py::value_error(std::string("actions: ") + e.what());
    } catch (const std::logic_error& e) {
      throw py::value_error(std::string("step: ") + e.what());
    }
    py::list infos;
    const auto masks = this->masks();
    for (int k = 0; k < uavs(); ++k) {
      const auto uk = static_cast<std::size_t>(k);
      py::dict info;
      info["energy_j"] = r.energy_j[uk];
      info["secrecy_bps_hz"] = r.r_sr;
      info["objective_bps_hz"] = r.objective;
      info["out_of_area"] = static_cast<bool>(r.out_of_area[uk]);
      info["collision"] = static_cast<bool>(r.collision[uk]);
      info["action_mask"] = masks[uk];
      info["precode_status"] = std::string(hetuav::to_string(r.precode.status));
      infos.append(info);
    }
    return py::make_tuple(observations(), py::array_t<double>(r.rewards.size(), r.rewards.data()),
                          r.done, infos);
  }

  // Each UAV's admissible actions for the next slot, given the others' current positions.
  // (int8, as Gymnasium's Discrete.sample(mask=...) takes it.)
  std::vector<py::array_t<std::int8_t>> masks() const {
    const auto safe = hetuav::SafeActions::for_model(sc_.params);
    std::vector<py::array_t<std::int8_t>> out;
    std::vector<char> mask;
    for (int k = 0; k < uavs(); ++k) {
      safe.admissible(env_->state().uav_positions, static_cast<std::size_t>(k), mask);
      py::array_t<std::int8_t> m(static_cast<py::ssize_t>(mask.size()));
      auto v = m.mutable_unchecked<1>();
      for (std::size_t a = 0; a < mask.size(); ++a)
        v(static_cast<py::ssize_t>(a)) = static_cast<std::int8_t>(mask[a] != 0);
      out.push_back(std::move(m));
    }
    return out;
  }

  py::list observations() const {
    const hetuav::SwarmState st =
        hetuav::swarm_state(sc_, env_->state().uav_positions, env_->state().previous_moves);
    py::list out;
    hetuav::TokenMatrix tok;
    for (int k = 0; k < uavs(); ++k) {
      hetuav::encode_observation(st, k, tok, layout_);
      py::array_t<float> a(
          {static_cast<py::ssize_t>(tok.rows()), static_cast<py::ssize_t>(tok.cols())});
      std::copy(tok.data(), tok.data() + tok.size(), a.mutable_data());
      out.append(a);
    }
    return out;
  }

  py::dict totals() const {
    const auto& t = env_->totals();
    py::dict d;
    d["cumulative_secrecy_bps_hz"] = t.cumulative_secrecy;
    d["cumulative_objective_bps_hz"] = t.cumulative_objective;
    d["energy_j"] = t.energy_j;
    d["reward"] = t.reward;
    d["collisions"] = t.collisions;
    d["out_of_area"] = t.out_of_area;
    return d;
  }

  std::vector<std::vector<double>> positions() const {
    std::vector<std::vector<double>> out;
    for (const auto& p : env_->state().uav_positions) out.push_back({p.x(), p.y()});
    return out;
  }

 private:
  hetuav::Scenario sc_;
  std::unique_ptr<hetuav::Environment> env_;
  hetuav::TokenLayout layout_;
  std::mutex mu_;
};

// A planner over a scenario (the heuristic expert or the SCA planner): the swarm's next actions
// from the UAVs' positions.
template <class P>
class Planner {
 public:
  Planner(const std::string& scenario, const std::string& scenarios_dir)
      : sc_(load_scenario(scenario, scenarios_dir)), planner_(sc_) {}
  std::vector<int> act(const std::vector<std::vector<double>>& positions) const {
    if (positions.size() != sc_.uavs.size())
      throw py::value_error("positions: " + std::to_string(positions.size()) + " for " +
                            std::to_string(sc_.uavs.size()) + " UAVs");
    std::vector<hetuav::Vec2> at;
    for (const auto& p : positions) {
      if (p.size() < 2) throw py::value_error("positions: each needs x and y");
      at.emplace_back(p[0], p[1]);
    }
    py::gil_scoped_release free;
    return planner_.act(at);
  }

 private:
  hetuav::Scenario sc_;
  P planner_;
};

}  // namespace

PYBIND11_MODULE(_core, m) {
  m.doc() = "hetuav's core in-process (see the hetuav package)";
  m.def("precode", &precode, py::arg("request"),
        "/v1/precode in-process: request and answer as JSON text");
  m.def("evaluate", &evaluate, py::arg("request"), "/v1/evaluate in-process (JSON text)");
  m.def("plan", &plan, py::arg("request"), py::arg("policies_dir"),
        "/v1/plan in-process over the policies of a directory (JSON text)");
  m.def("scenario", &scenario_json, py::arg("name"), py::arg("scenarios_dir") = "",
        "A built-in scenario (or a JSON file) as JSON text");
  m.def("tune_process", &hetuav::tune_process,
        "Process-wide settings the Ipopt-based precoders want (glibc keeps freed memory, one "
        "BLAS thread unless chosen): an explicit choice of the application");
  m.attr("token_features") = hetuav::kTokenFeatures;  // v1's; an Env's own is Env.features
  py::class_<Planner<hetuav::HeuristicExpert>>(m, "HeuristicExpert")
      .def(py::init<const std::string&, const std::string&>(), py::arg("scenario"),
           py::arg("scenarios_dir") = "")
      .def("act", &Planner<hetuav::HeuristicExpert>::act, py::arg("positions"));
  py::class_<Planner<hetuav::ScaPlanner>>(m, "ScaPlanner")
      .def(py::init<const std::string&, const std::string&>(), py::arg("scenario"),
           py::arg("scenarios_dir") = "")
      .def("act", &Planner<hetuav::ScaPlanner>::act, py::arg("positions"));
  py::class_<Env>(m, "Env")
      .def(py::init<const std::string&, const std::string&, int, int, std::optional<double>,
                    const std::string&, const std::string&>(),
           py::arg("scenario"), py::arg("precoder") = "s2dc", py::arg("slots") = 0,
           py::arg("max_iterations") = 30, py::arg("deadline_ms") = py::none(),
           py::arg("scenarios_dir") = "", py::arg("observation") = "hetuav-tokens-v1")
      .def_property_readonly("uavs", &Env::uavs)
      .def_property_readonly("actions", &Env::actions)
      .def_property_readonly("slots", &Env::slots)
      .def_property_readonly("tokens", &Env::tokens)
      .def_property_readonly("features", &Env::features)
      .def("scenario", &Env::scenario_text)
      .def("reset", &Env::reset, py::arg("seed"))
      .def("step", &Env::step, py::arg("actions"))
      .def("masks", &Env::masks)
      .def("observations", &Env::observations)
      .def("totals", &Env::totals)
      .def("positions", &Env::positions);
}
