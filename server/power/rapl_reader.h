// Energy counters of Intel RAPL (and AMD's compatible driver) through Linux powercap
// sysfs: <root>/intel-rapl:<N>/energy_uj is a package's energy in microjoules, wrapping
// to 0 after max_energy_range_uj. Only top-level package domains are summed: the
// subdomains (intel-rapl:N:M: core, uncore, dram) are parts of or beside a package, and
// "psys" overlaps the packages, so adding them would count energy twice.
//
//   auto rapl = RaplReader::Open("/sys/class/powercap");  // NotFound / PermissionDenied
//   double j = (*rapl)->ReadDeltaJoules().value();          // since the previous read
//
// Since Linux 5.10 energy_uj is readable by root only (CVE-2020-8694), so unprivileged
// daemons usually get PermissionDenied and fall back to the CPU model (power_monitor.h).
// Not thread-safe: PowerMonitor serialises calls.
#pragma once

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "absl/status/statusor.h"

namespace potamoi::server::power {

class RaplReader {
 public:
  // Finds and reads every package domain once (that read is the baseline).
  // NotFound: no domain under `root`; PermissionDenied / Internal: a counter unreadable.
  static absl::StatusOr<std::unique_ptr<RaplReader>> Open(const std::string& root);

  // Joules consumed by all packages since the previous call (or Open). A counter that
  // went down wrapped: the delta is (max_range - previous) + current. Errors leave the
  // baselines unchanged, so the next success covers the whole gap.
  absl::StatusOr<double> ReadDeltaJoules();

  // "package-0 (intel-rapl:0)", ...
  std::vector<std::string> domain_names() const;

 private:
  struct Domain {
    std::string dir, name;
    uint64_t max_range_uj = 0;  // 0: unknown; a decrease is then taken as a reset
    uint64_t last_uj = 0;
  };
  explicit RaplReader(std::vector<Domain> domains) : domains_(std::move(domains)) {}
  std::vector<Domain> domains_;
};

// Reads one unsigned integer from a sysfs file. NotFound, PermissionDenied, or
// InvalidArgument when the content is not a number.
absl::StatusOr<uint64_t> ReadSysfsUint(const std::string& path);

}  // namespace potamoi::server::power
