// Helpers shared by the api engineer's engine tests (api_*, pre_*, post_*, tokenizer_*,
// cache_*): temporary directories, running the reference Python, reading files.
#pragma once

#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <map>
#include <memory>
#include <sstream>
#include <string>
#include <vector>

#include "nlohmann/json.hpp"

namespace potamoi::engine::testing {

inline std::string SourceDir() {
  const char* s = std::getenv("POTAMOI_SOURCE_DIR");
  return s != nullptr ? s : ".";
}

// A fresh directory under the system temp dir, removed at destruction.
class TempDir {
 public:
  explicit TempDir(const std::string& tag) {
    std::string tmpl =
        (std::filesystem::temp_directory_path() / ("potamoi_" + tag + "_XXXXXX")).string();
    std::vector<char> buf(tmpl.begin(), tmpl.end());
    buf.push_back('\0');
    if (mkdtemp(buf.data()) != nullptr) path_ = buf.data();
  }
  ~TempDir() {
    std::error_code ec;
    if (!path_.empty()) std::filesystem::remove_all(path_, ec);
  }
  const std::string& path() const { return path_; }

 private:
  std::string path_;
};

// Runs `/usr/bin/python3 <script relative to the source dir> <args>`; returns the exit code.
inline int RunPython(const std::string& script, const std::string& args) {
  const std::string cmd = "/usr/bin/python3 '" + SourceDir() + "/" + script + "' " + args;
  return std::system(cmd.c_str());
}

inline std::string ReadFile(const std::string& path) {
  std::ifstream f(path, std::ios::binary);
  std::stringstream ss;
  ss << f.rdbuf();
  return ss.str();
}

inline std::string FromHex(const std::string& hex) {
  std::string out;
  for (size_t i = 0; i + 1 < hex.size(); i += 2) {
    out.push_back(static_cast<char>(std::stoi(hex.substr(i, 2), nullptr, 16)));
  }
  return out;
}

// A whole .safetensors file in memory (test inputs only: no validation beyond bounds).
class SafeTensors {
 public:
  struct Entry {
    std::string dtype;
    std::vector<int64_t> shape;
    size_t begin = 0, end = 0;
  };
  bool Load(const std::string& path) {
    bytes_ = ReadFile(path);
    if (bytes_.size() < 8) return false;
    uint64_t n = 0;
    for (int i = 7; i >= 0; --i) n = (n << 8) | static_cast<unsigned char>(bytes_[i]);
    if (8 + n > bytes_.size()) return false;
    const auto header = nlohmann::json::parse(bytes_.substr(8, n), nullptr, false);
    if (!header.is_object()) return false;
    data_offset_ = 8 + n;
    for (const auto& [name, v] : header.items()) {
      if (name == "__metadata__") continue;
      Entry e{v["dtype"].get<std::string>(), v["shape"].get<std::vector<int64_t>>(),
              v["data_offsets"][0].get<size_t>(), v["data_offsets"][1].get<size_t>()};
      entries_[name] = e;
    }
    return true;
  }
  bool Has(const std::string& name) const { return entries_.count(name) > 0; }
  const Entry& Get(const std::string& name) const { return entries_.at(name); }
  template <typename T>
  std::vector<T> Values(const std::string& name) const {
    const Entry& e = entries_.at(name);
    std::vector<T> out((e.end - e.begin) / sizeof(T));
    std::memcpy(out.data(), bytes_.data() + data_offset_ + e.begin, out.size() * sizeof(T));
    return out;
  }

 private:
  std::string bytes_;
  size_t data_offset_ = 0;
  std::map<std::string, Entry> entries_;
};

// The reference's parity fixtures (tools/reference/fixtures.py). Uses the directory in
// $POTAMOI_API_FIXTURES when it holds an index.json (ctest generates it once for all
// engine tests), otherwise generates a private copy. ok() is false if the script failed.
class Fixtures {
 public:
  Fixtures() {
    const char* env = std::getenv("POTAMOI_API_FIXTURES");
    if (env != nullptr && std::filesystem::exists(std::string(env) + "/index.json")) {
      dir_ = env;
    } else {
      temp_ = std::make_unique<TempDir>("fixtures");
      dir_ = temp_->path();
      if (RunPython("tools/reference/fixtures.py", "--out '" + dir_ + "' > /dev/null") != 0) return;
    }
    ok_ = inputs.Load(dir_ + "/inputs.safetensors") && outputs.Load(dir_ + "/outputs.safetensors");
    if (ok_) index = nlohmann::json::parse(ReadFile(dir_ + "/index.json"), nullptr, false);
    ok_ = ok_ && index.is_object();
  }
  bool ok() const { return ok_; }
  const std::string& dir() const { return dir_; }
  std::string path(const std::string& name) const { return dir_ + "/" + name; }

  SafeTensors inputs, outputs;
  nlohmann::json index;

 private:
  std::unique_ptr<TempDir> temp_;
  std::string dir_;
  bool ok_ = false;
};

}  // namespace potamoi::engine::testing
