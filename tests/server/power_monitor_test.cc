// RAPL through a fake powercap tree written by the test (wrap-around included), the CPU
// model with an injected clock and CPU time, and batch energy attribution.
#include "server/power/power_monitor.h"

#include <chrono>
#include <filesystem>
#include <fstream>
#include <string>

#include "gtest/gtest.h"
#include "server/power/process_stats.h"
#include "server/power/rapl_reader.h"

namespace potamoi::server::power {
namespace {

namespace fs = std::filesystem;

class FakeSysfs {
 public:
  FakeSysfs() : root_(fs::path(::testing::TempDir()) / ("powercap-" + std::to_string(++n_))) {
    fs::remove_all(root_);
    fs::create_directories(root_);
  }
  ~FakeSysfs() { fs::remove_all(root_); }
  void Domain(const std::string& dir, const std::string& name, uint64_t energy_uj,
              uint64_t max_uj) {
    fs::create_directories(root_ / dir);
    Write(dir + "/name", name);
    Write(dir + "/max_energy_range_uj", std::to_string(max_uj));
    SetEnergy(dir, energy_uj);
  }
  void SetEnergy(const std::string& dir, uint64_t uj) {
    Write(dir + "/energy_uj", std::to_string(uj));
  }
  void Write(const std::string& rel, const std::string& text) {
    std::ofstream(root_ / rel) << text << "\n";
  }
  std::string root() const { return root_.string(); }

 private:
  static inline int n_ = 0;
  fs::path root_;
};

TEST(RaplReader, SumsPackagesOnly) {
  FakeSysfs sys;
  sys.Domain("intel-rapl:0", "package-0", 1'000'000, 262'143'328'850);
  sys.Domain("intel-rapl:1", "package-1", 5'000'000, 262'143'328'850);
  sys.Domain("intel-rapl:0:0", "core", 0, 262'143'328'850);  // subdomain: ignored
  sys.Domain("intel-rapl:2", "psys", 0, 262'143'328'850);    // overlaps: ignored
  auto rapl = RaplReader::Open(sys.root());
  ASSERT_TRUE(rapl.ok()) << rapl.status();
  EXPECT_EQ((*rapl)->domain_names().size(), 2u);
  sys.SetEnergy("intel-rapl:0", 3'000'000);    // +2 J
  sys.SetEnergy("intel-rapl:1", 5'500'000);    // +0.5 J
  sys.SetEnergy("intel-rapl:0:0", 9'000'000);  // not counted
  auto d = (*rapl)->ReadDeltaJoules();
  ASSERT_TRUE(d.ok()) << d.status();
  EXPECT_DOUBLE_EQ(*d, 2.5);
  EXPECT_DOUBLE_EQ(*(*rapl)->ReadDeltaJoules(), 0.0);
}

TEST(RaplReader, HandlesWrapAround) {
  FakeSysfs sys;
  sys.Domain("intel-rapl:0", "package-0", 9'000'000, 10'000'000);  // 1 J before the wrap
  auto rapl = RaplReader::Open(sys.root());
  ASSERT_TRUE(rapl.ok()) << rapl.status();
  sys.SetEnergy("intel-rapl:0", 500'000);  // wrapped: 1 J + 0.5 J
  EXPECT_DOUBLE_EQ(*(*rapl)->ReadDeltaJoules(), 1.5);
}

TEST(RaplReader, NotFoundWithoutDomains) {
  FakeSysfs sys;
  EXPECT_EQ(RaplReader::Open(sys.root()).status().code(), absl::StatusCode::kNotFound);
  EXPECT_EQ(RaplReader::Open("/nonexistent/powercap").status().code(), absl::StatusCode::kNotFound);
}

TEST(RaplReader, RejectsGarbage) {
  FakeSysfs sys;
  sys.Domain("intel-rapl:0", "package-0", 0, 100);
  sys.Write("intel-rapl:0/energy_uj", "not a number");
  EXPECT_EQ(RaplReader::Open(sys.root()).status().code(), absl::StatusCode::kInvalidArgument);
}

struct FakeTime {
  absl::Time now = absl::FromUnixSeconds(1000);
  double cpu = 0;
};

PowerOptions TestOptions(FakeTime* t, const std::string& mode, const std::string& root) {
  PowerOptions o;
  o.mode = mode;
  o.sysfs_root = root;
  o.watts_per_busy_core = 10;
  o.idle_watts = 2;
  o.start_thread = false;
  o.now = [t] { return t->now; };
  o.cpu_seconds = [t] { return t->cpu; };
  return o;
}

TEST(PowerMonitor, CpuModelIntegratesCpuTimeAndIdle) {
  FakeTime t;
  PowerSample last;
  auto m = PowerMonitor::Create(TestOptions(&t, "cpu_model", "/nonexistent"),
                                [&](const PowerSample& s) { last = s; });
  ASSERT_TRUE(m.ok()) << m.status();
  EXPECT_EQ((*m)->source(), PowerSource::kCpuModel);
  t.now += absl::Seconds(2);
  t.cpu += 3;  // 1.5 cores busy on average
  PowerSample s = (*m)->Poll();
  EXPECT_EQ(s.source, PowerSource::kCpuModel);
  EXPECT_DOUBLE_EQ(s.joules_delta, 2 * 2 + 10 * 3);
  EXPECT_DOUBLE_EQ(s.watts, 17);
  EXPECT_DOUBLE_EQ(last.joules_total, 34);
}

TEST(PowerMonitor, AutoPrefersRaplAndReportsWatts) {
  FakeSysfs sys;
  sys.Domain("intel-rapl:0", "package-0", 0, 1'000'000'000);
  FakeTime t;
  auto m = PowerMonitor::Create(TestOptions(&t, "auto", sys.root()));
  ASSERT_TRUE(m.ok()) << m.status();
  EXPECT_EQ((*m)->source(), PowerSource::kRapl);
  t.now += absl::Seconds(4);
  sys.SetEnergy("intel-rapl:0", 100'000'000);  // 100 J in 4 s
  PowerSample s = (*m)->Poll();
  EXPECT_EQ(s.source, PowerSource::kRapl);
  EXPECT_DOUBLE_EQ(s.watts, 25);
}

TEST(PowerMonitor, RaplModeFailsWhenUnreadable) {
  FakeTime t;
  EXPECT_EQ(PowerMonitor::Create(TestOptions(&t, "rapl", "/nonexistent")).status().code(),
            absl::StatusCode::kNotFound);
  EXPECT_EQ(PowerMonitor::Create(TestOptions(&t, "solar", "")).status().code(),
            absl::StatusCode::kInvalidArgument);
}

TEST(PowerMonitor, FallsBackToCpuModelAfterRepeatedFailures) {
  FakeSysfs sys;
  sys.Domain("intel-rapl:0", "package-0", 0, 1'000'000'000);
  FakeTime t;
  PowerOptions o = TestOptions(&t, "auto", sys.root());
  o.failure_threshold = 2;
  auto m = PowerMonitor::Create(o);
  ASSERT_TRUE(m.ok());
  sys.SetEnergy("intel-rapl:0", 5'000'000);  // 5 J
  t.now += absl::Seconds(1);
  EXPECT_DOUBLE_EQ((*m)->Poll().joules_total, 5);
  sys.Write("intel-rapl:0/energy_uj", "garbage");
  EXPECT_EQ((*m)->Poll().source, PowerSource::kRapl) << "one failure is tolerated";
  t.now += absl::Seconds(1);
  t.cpu += 1;
  PowerSample s = (*m)->Poll();
  EXPECT_EQ(s.source, PowerSource::kCpuModel);
  EXPECT_GE(s.joules_total, 5) << "the energy counter stays monotonic across the switch";
  t.now += absl::Seconds(1);
  t.cpu += 1;
  EXPECT_DOUBLE_EQ((*m)->Poll().joules_delta, 2 + 10);
}

TEST(PowerMonitor, AttributesOverlappingBatchesWithoutDoubleCounting) {
  FakeTime t;
  auto m = PowerMonitor::Create(TestOptions(&t, "cpu_model", ""));
  ASSERT_TRUE(m.ok());
  PowerOptions o;
  // Batch A alone for 1 s, then A and B together for 2 s, then B alone for 1 s; one
  // core busy throughout: 12 W.
  auto a = (*m)->BeginBatch();
  t.now += absl::Seconds(1);
  t.cpu += 1;
  auto b = (*m)->BeginBatch();
  t.now += absl::Seconds(2);
  t.cpu += 2;
  const double ea = (*m)->EndBatch(a);
  t.now += absl::Seconds(1);
  t.cpu += 1;
  const double eb = (*m)->EndBatch(b);
  EXPECT_DOUBLE_EQ(ea, 12 * (1 + 2.0 / 2));
  EXPECT_DOUBLE_EQ(eb, 12 * (2.0 / 2 + 1));
  EXPECT_DOUBLE_EQ(ea + eb, 12 * 4) << "the 4 s of energy, each joule charged once";
}

TEST(ProcessStats, ReadsOwnUsage) {
  auto cpu = ProcessCpuSeconds();
  ASSERT_TRUE(cpu.ok());
  // It counts: a reader that always said 0 passed a ">= 0" check. Spin until 20 ms of CPU
  // more are read (bounded at 5 s of wall time, for a loaded machine).
  const auto give_up = std::chrono::steady_clock::now() + std::chrono::seconds(5);
  volatile double sink = 0;
  absl::StatusOr<double> later = cpu;
  while (later.ok() && *later <= *cpu + 0.02 && std::chrono::steady_clock::now() < give_up) {
    for (int i = 0; i < 100000; ++i) sink = sink + 1;
    later = ProcessCpuSeconds();
  }
  ASSERT_TRUE(later.ok());
  EXPECT_GT(*later, *cpu + 0.02);
  auto rss = ResidentMemoryBytes();
  ASSERT_TRUE(rss.ok());
  EXPECT_GT(*rss, 1u << 20);
}

}  // namespace
}  // namespace potamoi::server::power
