#include <dlfcn.h>

#include <cstdlib>
#include <filesystem>
#include <mutex>

#include "engine/tokenizer/sentencepiece_model.h"

namespace potamoi::engine::tokenizer {
namespace {

// The sanitizer runtimes refuse RTLD_DEEPBIND; sanitizer builds load the plugin without
// it, which is safe only in processes that do not also link the system protobuf (the
// engine's own tests). docs/engine.md says so.
#if defined(__SANITIZE_ADDRESS__) || defined(__SANITIZE_THREAD__)
constexpr int kDlopenFlags = RTLD_NOW | RTLD_LOCAL;
#else
constexpr int kDlopenFlags = RTLD_NOW | RTLD_LOCAL | RTLD_DEEPBIND;
#endif

std::vector<std::string> CandidatePaths() {
  std::vector<std::string> paths;
  if (const char* env = std::getenv("POTAMOI_SPM_PLUGIN"); env && *env) paths.emplace_back(env);
  std::error_code ec;
  const auto exe = std::filesystem::read_symlink("/proc/self/exe", ec);
  if (!ec) {
    paths.push_back((exe.parent_path() / "../lib/potamoi/libpotamoi_spm.so").string());
  }
  paths.emplace_back(POTAMOI_SPM_PLUGIN_BUILD_PATH);
  return paths;
}

struct Plugin {
  SentencePieceFactory factory = nullptr;
  std::string error;
};

const Plugin& LoadPlugin() {
  static const Plugin plugin = [] {
    Plugin p;
    std::string tried;
    for (const auto& path : CandidatePaths()) {
      if (!std::filesystem::exists(path)) {
        tried += " " + path + " (absent);";
        continue;
      }
      void* handle =
          dlopen(path.c_str(), kDlopenFlags);  // never closed: lives as long as the process
      if (handle == nullptr) {
        tried += " " + path + " (" + dlerror() + ");";
        continue;
      }
      p.factory =
          reinterpret_cast<SentencePieceFactory>(dlsym(handle, kSentencePieceFactorySymbol));
      if (p.factory != nullptr) return p;
      tried += " " + path + " (no " + kSentencePieceFactorySymbol + ");";
    }
    p.error =
        "cannot load the SentencePiece plugin libpotamoi_spm.so; set POTAMOI_SPM_PLUGIN "
        "to its path. Tried:" +
        tried;
    return p;
  }();
  return plugin;
}

}  // namespace

std::unique_ptr<SentencePieceModel> LoadSentencePieceModel(std::string_view bytes,
                                                           std::string* error) {
  const Plugin& plugin = LoadPlugin();
  if (plugin.factory == nullptr) {
    *error = plugin.error;
    return nullptr;
  }
  return std::unique_ptr<SentencePieceModel>(plugin.factory(bytes.data(), bytes.size(), error));
}

}  // namespace potamoi::engine::tokenizer
