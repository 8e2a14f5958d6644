#include "engine/tokenizer/tokenizer.h"

#include <utility>

#include "absl/status/status.h"
#include "absl/strings/str_cat.h"
#include "engine/tokenizer/normalizer.h"
#include "engine/tokenizer/sentencepiece_model.h"

namespace potamoi::engine::tokenizer {
namespace {

constexpr std::string_view kWordStart = "\xE2\x96\x81";  // U+2581 '▁'

// Last code point of a UTF-8 string that ends at `end` (exclusive); false if none.
bool LastCodePoint(std::string_view s, size_t end, char32_t* cp, size_t* start) {
  if (end == 0) return false;
  size_t i = end - 1;
  while (i > 0 && (static_cast<unsigned char>(s[i]) & 0xC0) == 0x80) --i;
  size_t pos = i;
  if (!DecodeUtf8(s.substr(0, end), &pos, cp) || pos != end) return false;
  *start = i;
  return true;
}

size_t CodePointCount(std::string_view s) {
  size_t n = 0;
  for (unsigned char c : s) n += (c & 0xC0) != 0x80;
  return n;
}

}  // namespace

Tokenizer::Tokenizer(std::unique_ptr<SentencePieceModel> sp, const TokenizerOptions& options)
    : sp_(std::move(sp)), options_(options) {}
Tokenizer::~Tokenizer() = default;

absl::StatusOr<std::unique_ptr<Tokenizer>> Tokenizer::FromModelBytes(
    std::string_view model_bytes, const TokenizerOptions& options) {
  if (options.max_tokens < 2) {
    return absl::InvalidArgumentError(
        absl::StrCat("tokenizer max_tokens: expected >= 2, got ", options.max_tokens));
  }
  std::string error;
  auto sp = LoadSentencePieceModel(model_bytes, &error);
  if (sp == nullptr) return absl::InvalidArgumentError(absl::StrCat("tokenizer: ", error));
  for (std::string_view piece : {"[CLS]", "[SEP]"}) {
    if (!sp->HasPiece(piece)) {
      return absl::InvalidArgumentError(absl::StrCat("tokenizer: the SentencePiece model has no '",
                                                     std::string(piece), "' piece"));
    }
  }
  std::unique_ptr<Tokenizer> tok(new Tokenizer(std::move(sp), options));
  tok->cls_id_ = tok->sp_->PieceToId("[CLS]");
  tok->sep_id_ = tok->sp_->PieceToId("[SEP]");
  return tok;
}

int Tokenizer::vocab_size() const { return sp_->vocab_size(); }

absl::StatusOr<std::string> Tokenizer::Normalize(std::string_view text) const {
  std::string out;
  if (!NormalizeAlbertText(text, &out)) {
    return absl::InvalidArgumentError("prompt is not valid UTF-8");
  }
  return out;
}

absl::Status Tokenizer::SplitDigitComma(const std::string& piece,
                                        std::vector<std::string>* out) const {
  // piece[:-1] with every '▁' removed.
  std::string stem = piece.substr(0, piece.size() - 1);
  for (size_t at; (at = stem.find(kWordStart)) != std::string::npos;) {
    stem.erase(at, kWordStart.size());
  }
  std::vector<std::string> sub;
  std::string error;
  if (!sp_->EncodePieces(stem, &sub, &error)) {
    return absl::InternalError(absl::StrCat("SentencePiece: ", error));
  }
  const bool piece_starts_word = piece.compare(0, kWordStart.size(), kWordStart) == 0;
  if (!piece_starts_word && !sub.empty() && sub[0].compare(0, kWordStart.size(), kWordStart) == 0) {
    if (sub[0].size() == kWordStart.size()) {
      sub.erase(sub.begin());
    } else {
      sub[0].erase(0, kWordStart.size());
    }
  }
  for (auto& s : sub) out->push_back(std::move(s));
  out->push_back(",");
  return absl::OkStatus();
}

absl::Status Tokenizer::EncodeNormalized(std::string_view normalized, Tokens* out) const {
  std::vector<std::string> pieces, split;
  std::string error;
  if (!sp_->EncodePieces(normalized, &pieces, &error)) {
    return absl::InternalError(absl::StrCat("SentencePiece: ", error));
  }
  split.reserve(pieces.size());
  for (auto& piece : pieces) {
    char32_t last = 0, before = 0;
    size_t last_start = 0, before_start = 0;
    const bool resplit = CodePointCount(piece) > 1 &&
                         LastCodePoint(piece, piece.size(), &last, &last_start) && last == U',' &&
                         LastCodePoint(piece, last_start, &before, &before_start) &&
                         IsUnicodeDigit(before);
    if (resplit) {
      auto status = SplitDigitComma(piece, &split);
      if (!status.ok()) return status;
    } else {
      split.push_back(std::move(piece));
    }
  }
  const size_t max_body = static_cast<size_t>(options_.max_tokens) - 2;
  out->truncated = split.size() > max_body;
  const size_t n = out->truncated ? max_body : split.size();
  out->ids.clear();
  out->ids.reserve(n + 2);
  out->ids.push_back(cls_id_);
  for (size_t i = 0; i < n; ++i) out->ids.push_back(sp_->PieceToId(split[i]));
  out->ids.push_back(sep_id_);
  out->normalized.assign(normalized);
  return absl::OkStatus();
}

absl::StatusOr<Tokens> Tokenizer::Encode(std::string_view text) const {
  Tokens tokens;
  if (!NormalizeAlbertText(text, &tokens.normalized)) {
    return absl::InvalidArgumentError("prompt is not valid UTF-8");
  }
  const std::string normalized = std::move(tokens.normalized);
  auto status = EncodeNormalized(normalized, &tokens);
  if (!status.ok()) return status;
  return tokens;
}

}  // namespace potamoi::engine::tokenizer
