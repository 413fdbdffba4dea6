// The paper's two experiments, reduced (a few kinematic trials), through the very commands a
// user runs: deploy/experiment.sh over build/bin/sprr_sim, then the report. The checks are on
// what summary.json says, not only that files exist.

#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>
#include <vector>

#include "support/repo.h"

namespace sprr::agents {
namespace {

namespace fs = std::filesystem;

using test::RepoRoot;
fs::path BuildDir() { return fs::read_symlink("/proc/self/exe").parent_path().parent_path(); }

struct Experiment {
  int exit_code = -1;
  nlohmann::json summary;
  fs::path out;
  std::string log;
};

Experiment RunExperiment(const std::string& which, int trials) {
  Experiment e;
  e.out = fs::path(::testing::TempDir()) / ("sprr_" + which);
  fs::remove_all(e.out);
  const fs::path log = e.out.string() + ".log";
  const pid_t pid = fork();
  if (pid == 0) {
    setenv("SPRR_SKIP_BUILD", "1", 1);
    setenv("SPRR_NO_LATEST", "1", 1);
    setenv("BUILD_DIR", BuildDir().c_str(), 1);
    std::FILE* f = std::fopen(log.c_str(), "w");
    if (f != nullptr) {
      dup2(fileno(f), STDOUT_FILENO);
      dup2(fileno(f), STDERR_FILENO);
    }
    const std::string script = (RepoRoot() / "deploy/experiment.sh").string();
    const std::string n = std::to_string(trials);
    execl(script.c_str(), script.c_str(), which.c_str(), "--trials", n.c_str(), "--fidelity",
          "kinematic", "--out", e.out.c_str(), static_cast<char*>(nullptr));
    _exit(127);
  }
  int status = 0;
  waitpid(pid, &status, 0);
  e.exit_code = WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
  std::ifstream lf(log);
  std::stringstream ss;
  ss << lf.rdbuf();
  e.log = ss.str();
  std::ifstream sf(e.out / "summary.json");
  if (sf) e.summary = nlohmann::json::parse(sf, nullptr, false);
  return e;
}

// What every group of either experiment must hold.
void ExpectGroup(const nlohmann::json& g, int trials, double t_limit_s, double r_s,
                 const std::string& name) {
  SCOPED_TRACE(name);
  EXPECT_EQ(g.value("trials", -1), trials);
  const int captured = g.value("captured", -1);
  EXPECT_GE(captured, 0);
  EXPECT_LE(captured, trials);
  EXPECT_DOUBLE_EQ(g.value("capture_rate", -1.0), static_cast<double>(captured) / trials);
  if (captured > 0) {
    EXPECT_LE(g["capture_time_median_s"].get<double>(), g["capture_time_max_s"].get<double>());
    EXPECT_LE(g["capture_time_max_s"].get<double>(), t_limit_s);
    EXPECT_GT(g["capture_time_mean_s"].get<double>(), 0.0);
  } else {
    EXPECT_TRUE(g["capture_time_mean_s"].is_null());
  }
  // Safety holds for every method, not only SPRR: every one moves inside its buffered region.
  EXPECT_GE(g["min_pursuer_separation_m"].get<double>(), 2 * r_s);
  EXPECT_GE(g["min_obstacle_clearance_m"].get<double>(), r_s);
  EXPECT_TRUE(g.value("separation_ok", false));
  EXPECT_TRUE(g.value("clearance_ok", false));
}

TEST(ExperimentTest, ReducedExp1CapturesEveryPolicySafely) {
  // GIVEN Exp1 with 3 kinematic trials per evader policy
  // WHEN deploy/experiment.sh runs it
  const Experiment e = RunExperiment("exp1", 3);
  // THEN the summary has the three policies, SPRR captured in every trial, safely, and Fig. 4
  ASSERT_EQ(e.exit_code, 0) << e.log;
  const auto& s = e.summary;
  ASSERT_TRUE(s.is_object()) << e.log;
  EXPECT_EQ(s.value("experiment", ""), "exp1");
  EXPECT_EQ(s.value("fidelity", ""), "kinematic");
  EXPECT_EQ(s.value("trials_per_group", 0), 3);
  const double r_s = s.value("r_safe_m", 0.0);
  EXPECT_DOUBLE_EQ(r_s, 0.3);
  ASSERT_EQ(s["groups"].size(), 5u);
  for (const char* policy : {"gp", "mcp", "pfp", "lookahead", "cover"}) {
    ASSERT_TRUE(s["groups"].contains(policy)) << policy;
    const auto& g = s["groups"][policy];
    ExpectGroup(g, 3, s.value("t_limit_s", 0.0), r_s, policy);
    EXPECT_EQ(g.value("captured", 0), 3) << policy;
    EXPECT_TRUE(g["representative_trial"].is_number_integer()) << policy;
  }
  EXPECT_GT(fs::file_size(e.out / "figures/fig4_exp1.png"), 1000u);
}

TEST(ExperimentTest, ReducedExp2PairsTheMethodsOnTheSameStarts) {
  // GIVEN Exp2 with 3 kinematic trials per method against an MCP evader
  // WHEN deploy/experiment.sh runs it
  const Experiment e = RunExperiment("exp2", 3);
  // THEN the summary has the three methods over the same starts, the paired comparison with
  // SPRR agrees with the per-trial table, and Figs. 5 and 6 exist
  ASSERT_EQ(e.exit_code, 0) << e.log;
  const auto& s = e.summary;
  ASSERT_TRUE(s.is_object()) << e.log;
  EXPECT_EQ(s.value("experiment", ""), "exp2");
  const double r_s = s.value("r_safe_m", 0.0);
  for (const char* method : {"sprr", "b_ecbvc", "bvc_g"}) {
    ASSERT_TRUE(s["groups"].contains(method)) << method;
    ExpectGroup(s["groups"][method], 3, s.value("t_limit_s", 0.0), r_s, method);
  }
  EXPECT_EQ(s["groups"]["sprr"].value("captured", 0), 3);
  for (const char* baseline : {"b_ecbvc", "bvc_g"}) {
    SCOPED_TRACE(baseline);
    ASSERT_TRUE(s["paired"].contains(baseline));
    const auto& p = s["paired"][baseline];
    const double fraction = p["sprr_faster_fraction"].get<double>();
    EXPECT_GE(fraction, 0.0);
    EXPECT_LE(fraction, 1.0);
    EXPECT_DOUBLE_EQ(fraction, p["sprr_faster_trials"].get<double>() / 3.0);
    EXPECT_DOUBLE_EQ(fraction, s["groups"][baseline]["sprr_faster_fraction"].get<double>());
    EXPECT_LE(p.value("trials_both_captured", 99),
              std::min(s["groups"]["sprr"].value("captured", 0),
                       s["groups"][baseline].value("captured", 0)));
  }
  // The trial table itself pairs the methods on the same seeds.
  std::ifstream csv(e.out / "trials.csv");
  std::string line;
  std::getline(csv, line);
  std::vector<std::string> seeds[3];
  while (std::getline(csv, line)) {
    std::stringstream ss(line);
    std::string method, policy, fidelity, trial, seed;
    std::getline(ss, method, ',');
    std::getline(ss, policy, ',');
    std::getline(ss, fidelity, ',');
    std::getline(ss, trial, ',');
    std::getline(ss, seed, ',');
    const int m = method == "sprr" ? 0 : method == "b_ecbvc" ? 1 : 2;
    seeds[m].push_back(seed);
  }
  EXPECT_EQ(seeds[0], seeds[1]);
  EXPECT_EQ(seeds[0], seeds[2]);
  EXPECT_EQ(seeds[0].size(), 3u);
  EXPECT_GT(fs::file_size(e.out / "figures/fig5_exp2.png"), 1000u);
  EXPECT_GT(fs::file_size(e.out / "figures/fig6_exp2.png"), 1000u);
}

}  // namespace
}  // namespace sprr::agents
