#include "server/power/rapl_reader.h"

#include <algorithm>
#include <cerrno>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "absl/strings/numbers.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/strip.h"

namespace potamoi::server::power {
namespace {

namespace fs = std::filesystem;

// "intel-rapl:0" is a top-level domain; "intel-rapl:0:1" a subdomain.
bool IsPackageDir(const std::string& base) {
  if (base.rfind("intel-rapl:", 0) != 0) return false;
  const std::string rest = base.substr(std::strlen("intel-rapl:"));
  return !rest.empty() && std::all_of(rest.begin(), rest.end(), ::isdigit);
}

std::string ReadName(const std::string& dir) {
  std::ifstream in(dir + "/name");
  std::string name;
  std::getline(in, name);
  return name;
}

}  // namespace

absl::StatusOr<uint64_t> ReadSysfsUint(const std::string& path) {
  std::ifstream in(path);
  if (!in) {
    if (errno == EACCES || errno == EPERM) {
      return absl::PermissionDeniedError(absl::StrCat(path, ": permission denied"));
    }
    return absl::NotFoundError(absl::StrCat(path, ": ", std::strerror(errno)));
  }
  std::stringstream text;
  text << in.rdbuf();
  uint64_t value = 0;
  if (!absl::SimpleAtoi(absl::StripAsciiWhitespace(text.str()), &value)) {
    return absl::InvalidArgumentError(absl::StrCat(path, ": not an unsigned integer"));
  }
  return value;
}

absl::StatusOr<std::unique_ptr<RaplReader>> RaplReader::Open(const std::string& root) {
  std::error_code ec;
  std::vector<Domain> domains;
  for (const auto& entry : fs::directory_iterator(root, ec)) {
    const std::string base = entry.path().filename().string();
    if (!IsPackageDir(base)) continue;
    Domain d;
    d.dir = entry.path().string();
    d.name = ReadName(d.dir);
    if (d.name == "psys") continue;
    auto energy = ReadSysfsUint(d.dir + "/energy_uj");
    if (!energy.ok()) return energy.status();
    d.last_uj = *energy;
    auto range = ReadSysfsUint(d.dir + "/max_energy_range_uj");
    d.max_range_uj = range.ok() ? *range : 0;
    domains.push_back(std::move(d));
  }
  if (domains.empty()) {
    return absl::NotFoundError(absl::StrCat("no RAPL package domain (intel-rapl:N) under ", root,
                                            ec ? absl::StrCat(": ", ec.message()) : ""));
  }
  std::sort(domains.begin(), domains.end(),
            [](const Domain& a, const Domain& b) { return a.dir < b.dir; });
  return std::unique_ptr<RaplReader>(new RaplReader(std::move(domains)));
}

absl::StatusOr<double> RaplReader::ReadDeltaJoules() {
  std::vector<uint64_t> now(domains_.size());
  for (size_t i = 0; i < domains_.size(); ++i) {
    auto v = ReadSysfsUint(domains_[i].dir + "/energy_uj");
    if (!v.ok()) return v.status();
    now[i] = *v;
  }
  uint64_t total_uj = 0;
  for (size_t i = 0; i < domains_.size(); ++i) {
    Domain& d = domains_[i];
    if (now[i] >= d.last_uj) {
      total_uj += now[i] - d.last_uj;
    } else if (d.max_range_uj > d.last_uj) {
      total_uj += (d.max_range_uj - d.last_uj) + now[i];
    } else {
      total_uj += now[i];  // range unknown: treat as a counter reset
    }
    d.last_uj = now[i];
  }
  return static_cast<double>(total_uj) * 1e-6;
}

std::vector<std::string> RaplReader::domain_names() const {
  std::vector<std::string> out;
  for (const auto& d : domains_) {
    out.push_back(absl::StrCat(d.name.empty() ? "?" : d.name, " (",
                               fs::path(d.dir).filename().string(), ")"));
  }
  return out;
}

}  // namespace potamoi::server::power
