// libpotamoi_spm.so: the only file that includes sentencepiece_processor.h (see
// sentencepiece_model.h for why it is a plugin). No Abseil or gRPC header here.
#include <sentencepiece_processor.h>

#include "engine/tokenizer/sentencepiece_model.h"

namespace potamoi::engine::tokenizer {
namespace {

class ProcessorModel final : public SentencePieceModel {
 public:
  bool Load(const char* bytes, size_t size, std::string* error) {
    const auto status = sp_.LoadFromSerializedProto({bytes, size});
    if (!status.ok()) *error = "cannot parse SentencePiece model: " + status.ToString();
    return status.ok();
  }

  bool EncodePieces(std::string_view text, std::vector<std::string>* pieces,
                    std::string* error) const override {
    pieces->clear();
    const auto status = sp_.Encode({text.data(), text.size()}, pieces);
    if (!status.ok()) *error = status.ToString();
    return status.ok();
  }

  int PieceToId(std::string_view piece) const override {
    return sp_.PieceToId({piece.data(), piece.size()});
  }

  bool HasPiece(std::string_view piece) const override {
    const int id = PieceToId(piece);
    return id != sp_.unk_id() || piece == sp_.IdToPiece(id);
  }

  int vocab_size() const override { return sp_.GetPieceSize(); }
  int unk_id() const override { return sp_.unk_id(); }

 private:
  sentencepiece::SentencePieceProcessor sp_;
};

}  // namespace
}  // namespace potamoi::engine::tokenizer

extern "C" __attribute__((visibility("default"))) potamoi::engine::tokenizer::SentencePieceModel*
potamoi_spm_from_bytes(const char* bytes, size_t size, std::string* error) {
  if (size == 0) {
    *error = "empty SentencePiece model";
    return nullptr;
  }
  auto model = std::make_unique<potamoi::engine::tokenizer::ProcessorModel>();
  if (!model->Load(bytes, size, error)) return nullptr;
  return model.release();
}
