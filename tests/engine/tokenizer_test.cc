// The C++ ALBERT tokenizer against golden pairs written by the reference tokenizer
// (tools/reference/potamoi_ref/tokenizer.py) at test time, plus its error paths.
#include "engine/tokenizer/tokenizer.h"

#include <sstream>

#include "engine/tokenizer/normalizer.h"
#include "gmock/gmock.h"
#include "gtest/gtest.h"
#include "tests/engine/api_test_util.h"

namespace potamoi::engine::tokenizer {
namespace {

using ::potamoi::engine::testing::FromHex;
using ::potamoi::engine::testing::ReadFile;
using ::potamoi::engine::testing::RunPython;
using ::potamoi::engine::testing::TempDir;

struct Golden {
  std::string text, normalized;
  std::vector<int32_t> ids;
  bool truncated = false;
};

class TokenizerGolden : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = new TempDir("tokenizer");
    ok_ = RunPython("tests/engine/tokenizer_golden.py", "--out '" + dir_->path() + "'") == 0;
    if (!ok_) return;
    model_ = ReadFile(dir_->path() + "/spiece.model");
    std::istringstream lines(ReadFile(dir_->path() + "/golden.tsv"));
    for (std::string line; std::getline(lines, line);) {
      std::vector<std::string> f;
      std::stringstream ls(line);
      for (std::string x; std::getline(ls, x, '\t');) f.push_back(x);
      if (f.size() != 4) continue;
      Golden g{FromHex(f[0]), FromHex(f[1]), {}, f[3] == "1"};
      std::istringstream ids(f[2]);
      for (int id; ids >> id;) g.ids.push_back(id);
      golden_->push_back(std::move(g));
    }
  }
  static void TearDownTestSuite() { delete dir_; }
  void SetUp() override { ASSERT_TRUE(ok_) << "tests/engine/tokenizer_golden.py failed"; }

  static inline TempDir* dir_ = nullptr;
  static inline bool ok_ = false;
  static inline std::string model_;
  static inline std::vector<Golden>* golden_ = new std::vector<Golden>();
};

TEST_F(TokenizerGolden, NormalisationMatchesReference) {
  ASSERT_GT(golden_->size(), 200u);
  for (const Golden& g : *golden_) {
    std::string out;
    ASSERT_TRUE(NormalizeAlbertText(g.text, &out)) << g.text;
    EXPECT_EQ(out, g.normalized) << "text: '" << g.text << "'";
  }
}

TEST_F(TokenizerGolden, IdsMatchReference) {
  auto tok = Tokenizer::FromModelBytes(model_, {.max_tokens = 50});
  ASSERT_TRUE(tok.ok()) << tok.status();
  int truncated = 0;
  for (const Golden& g : *golden_) {
    auto t = (*tok)->Encode(g.text);
    ASSERT_TRUE(t.ok()) << t.status();
    EXPECT_EQ(t->ids, g.ids) << "text: '" << g.text << "'";
    EXPECT_EQ(t->truncated, g.truncated) << "text: '" << g.text << "'";
    EXPECT_EQ(t->normalized, g.normalized) << "text: '" << g.text << "'";
    truncated += g.truncated;
  }
  EXPECT_GE(truncated, 1) << "the golden set should exercise truncation";
}

TEST_F(TokenizerGolden, SpecialIdsAndLayout) {
  auto tok = Tokenizer::FromModelBytes(model_, {.max_tokens = 8});
  ASSERT_TRUE(tok.ok()) << tok.status();
  EXPECT_EQ((*tok)->cls_id(), 2);
  EXPECT_EQ((*tok)->sep_id(), 3);
  auto empty = (*tok)->Encode("   ");
  ASSERT_TRUE(empty.ok());
  EXPECT_THAT(empty->ids, ::testing::ElementsAre(2, 3));
  EXPECT_FALSE(empty->truncated);
  auto longer = (*tok)->Encode(std::string(10000, 'a') + " boat boat boat boat boat boat boat");
  ASSERT_TRUE(longer.ok());
  EXPECT_EQ(longer->ids.size(), 8u);
  EXPECT_EQ(longer->ids.front(), 2);
  EXPECT_EQ(longer->ids.back(), 3);
  EXPECT_TRUE(longer->truncated);
}

TEST_F(TokenizerGolden, RejectsInvalidUtf8) {
  auto tok = Tokenizer::FromModelBytes(model_, {});
  ASSERT_TRUE(tok.ok());
  for (std::string bad : {std::string("\xff"), std::string("ab\xc3"), std::string("\xed\xa0\x80"),
                          std::string("\xc0\xaf"), std::string("\xf4\x90\x80\x80")}) {
    auto t = (*tok)->Encode(bad);
    EXPECT_EQ(t.status().code(), absl::StatusCode::kInvalidArgument)
        << "bytes of size " << bad.size();
  }
}

TEST(Tokenizer, RejectsBadModelBytes) {
  EXPECT_EQ(Tokenizer::FromModelBytes("", {}).status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_EQ(Tokenizer::FromModelBytes("not a model", {}).status().code(),
            absl::StatusCode::kInvalidArgument);
}

TEST(Normalizer, Utf8RoundTrip) {
  for (char32_t cp : {U'a', U'\u00e9', U'\u20ac', U'\U0001F6A2'}) {
    std::string s;
    AppendUtf8(cp, &s);
    size_t pos = 0;
    char32_t back = 0;
    ASSERT_TRUE(DecodeUtf8(s, &pos, &back));
    EXPECT_EQ(back, cp);
    EXPECT_EQ(pos, s.size());
  }
}

}  // namespace
}  // namespace potamoi::engine::tokenizer
