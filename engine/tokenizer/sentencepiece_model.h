// SentencePiece behind a small interface with plain std types.
//
// Debian's libsentencepiece carries its own copy of protobuf-lite 3.14 and exports those
// symbols. In a process that also links the system protobuf (3.21, through gRPC) the
// dynamic linker binds SentencePiece's protobuf calls to the system library and its
// version check aborts the process. So SentencePiece lives in a plugin,
// libpotamoi_spm.so (sentencepiece_plugin.cc), that LoadSentencePieceModel dlopens with
// RTLD_DEEPBIND: the plugin and libsentencepiece resolve their own protobuf first.
// The plugin is also the only file that includes sentencepiece_processor.h, whose
// `absl::string_view` clashes with the real Abseil.
#pragma once

#include <memory>
#include <string>
#include <string_view>
#include <vector>

namespace potamoi::engine::tokenizer {

class SentencePieceModel {
 public:
  virtual ~SentencePieceModel() = default;

  // Encodes `text` (SentencePiece applies the model's own normaliser) into pieces;
  // false with *error on failure. Thread-safe (const).
  virtual bool EncodePieces(std::string_view text, std::vector<std::string>* pieces,
                            std::string* error) const = 0;
  // Id of a piece; the unknown id for a piece not in the vocabulary.
  virtual int PieceToId(std::string_view piece) const = 0;
  // True when `piece` is in the vocabulary (not mapped to <unk>, unless it is "<unk>").
  virtual bool HasPiece(std::string_view piece) const = 0;
  virtual int vocab_size() const = 0;
  virtual int unk_id() const = 0;
};

// Parses a serialized ModelProto (the bytes of a spiece.model file). On failure returns
// nullptr and writes the reason to *error (also when the plugin cannot be loaded).
// The plugin is looked up in this order: $POTAMOI_SPM_PLUGIN; <executable dir>/../lib/
// potamoi/libpotamoi_spm.so (the installed layout); the build tree's copy.
std::unique_ptr<SentencePieceModel> LoadSentencePieceModel(std::string_view bytes,
                                                           std::string* error);

// Signature of the plugin's one exported function.
using SentencePieceFactory = SentencePieceModel* (*)(const char* bytes, size_t size,
                                                     std::string* error);
inline constexpr char kSentencePieceFactorySymbol[] = "potamoi_spm_from_bytes";

}  // namespace potamoi::engine::tokenizer
