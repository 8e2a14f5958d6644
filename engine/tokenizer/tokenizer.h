// The ALBERT tokenizer (spec §2.4) on a SentencePiece model: the engine's text front end.
//
//   POTAMOI_ASSIGN_OR_RETURN(auto tok, Tokenizer::FromModelBytes(model.tokenizer_model(),
//                                                               {.max_tokens = 50}));
//   POTAMOI_ASSIGN_OR_RETURN(Tokens t, tok->Encode("The red boat, 10, m"));
//   // t.ids = [CLS] ... [SEP], at most max_tokens; t.normalized is the prompt-cache key.
//
// Conventions, identical to tools/reference/potamoi_ref/tokenizer.py (Hugging Face
// AlbertTokenizer with remove_space, keep_accents=False, do_lower_case):
//   - text normalisation as in normalizer.h (whitespace, quotes, NFKD, lowercase);
//   - SentencePiece encoding to pieces;
//   - a piece longer than one character ending in ',' after a digit is re-encoded without
//     the ',' (and without '▁'), its leading '▁' is dropped when the original piece had
//     none, and ',' is appended as its own piece;
//   - pieces to ids (unknown pieces to <unk>);
//   - [CLS] ids [SEP]; longer sequences keep the first max_tokens - 2 ids (truncated).
//
// Thread-safe after construction: Encode is const and may run on any thread.
#pragma once

#include <cstdint>
#include <memory>
#include <string>
#include <string_view>
#include <vector>

#include "absl/status/statusor.h"

namespace potamoi::engine::tokenizer {

class SentencePieceModel;

struct TokenizerOptions {
  int max_tokens = 50;  // including [CLS] and [SEP]; at least 2
};

struct Tokens {
  std::vector<int32_t> ids;  // [CLS] ... [SEP], 2 <= size <= max_tokens
  std::string normalized;    // the text after ALBERT normalisation
  bool truncated = false;    // true when ids were dropped to fit max_tokens
};

class Tokenizer {
 public:
  // InvalidArgument for empty or unparsable model bytes, a model without [CLS]/[SEP]
  // pieces, or max_tokens < 2.
  static absl::StatusOr<std::unique_ptr<Tokenizer>> FromModelBytes(std::string_view model_bytes,
                                                                   const TokenizerOptions& options);
  ~Tokenizer();

  // ALBERT normalisation only; InvalidArgument when `text` is not valid UTF-8.
  absl::StatusOr<std::string> Normalize(std::string_view text) const;
  // Normalises and encodes. InvalidArgument for invalid UTF-8; Internal if SentencePiece
  // fails. An empty (or all-space) text gives [CLS] [SEP].
  absl::StatusOr<Tokens> Encode(std::string_view text) const;
  // Encodes text that is already normalised (for example a prompt-cache key).
  absl::Status EncodeNormalized(std::string_view normalized, Tokens* out) const;

  int max_tokens() const { return options_.max_tokens; }
  int vocab_size() const;
  int cls_id() const { return cls_id_; }
  int sep_id() const { return sep_id_; }

 private:
  Tokenizer(std::unique_ptr<SentencePieceModel> sp, const TokenizerOptions& options);
  // The ALBERT "digit," re-split of one piece, appending to *out.
  absl::Status SplitDigitComma(const std::string& piece, std::vector<std::string>* out) const;

  std::unique_ptr<SentencePieceModel> sp_;
  TokenizerOptions options_;
  int cls_id_ = 2, sep_id_ = 3;
};

}  // namespace potamoi::engine::tokenizer
