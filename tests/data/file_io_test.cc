// data/file_io: whole-file reads and the atomic write (which must write through links and
// devices such as /dev/stdout rather than rename over them).
#include "data/file_io.h"

#include <filesystem>
#include <string>
#include <tuple>

#include "gtest/gtest.h"
#include "tests/data/temp_dir.h"

namespace potamoi::data {
namespace {

namespace fs = std::filesystem;
using testing::TempDir;

TEST(WriteFileAtomically, WritesAndReplacesLeavingNoTemporary) {
  TempDir dir;
  const fs::path file = dir.path() / "out.json";
  ASSERT_TRUE(WriteFileAtomically(file, "first").ok());
  ASSERT_TRUE(WriteFileAtomically(file, "second").ok());
  auto got = ReadFile(file);
  ASSERT_TRUE(got.ok()) << got.status();
  EXPECT_EQ(*got, "second");
  EXPECT_FALSE(fs::exists(dir.path() / "out.json.tmp"));
}

TEST(WriteFileAtomically, WritesThroughASymlink) {
  TempDir dir;
  const fs::path target = dir.path() / "target.txt", link = dir.path() / "link.txt";
  ASSERT_TRUE(WriteFileAtomically(target, "old").ok());
  fs::create_symlink(target, link);
  ASSERT_TRUE(WriteFileAtomically(link, "new").ok());
  EXPECT_TRUE(fs::is_symlink(link)) << "the link was replaced by a file";
  EXPECT_EQ(*ReadFile(target), "new");
}

TEST(WriteFileAtomically, WritesToADeviceInPlace) {
  ASSERT_TRUE(WriteFileAtomically("/dev/null", "discarded").ok());
  EXPECT_TRUE(fs::is_character_file("/dev/null"));
  EXPECT_FALSE(fs::exists("/dev/null.tmp"));
}

TEST(WriteFileAtomically, FailsWithAMessageNamingThePath) {
  TempDir dir;
  const fs::path file = dir.path() / "missing" / "out.json";
  const absl::Status s = WriteFileAtomically(file, "x");
  EXPECT_EQ(s.code(), absl::StatusCode::kInternal);
  EXPECT_NE(s.message().find("missing"), std::string::npos) << s;
  EXPECT_EQ(WriteFileAtomically(dir.path(), "x").code(), absl::StatusCode::kInternal)
      << "a directory is not written over";
  EXPECT_TRUE(fs::is_directory(dir.path()));
}

TEST(ReadFile, ReportsMissingFilesAndDirectories) {
  TempDir dir;
  EXPECT_EQ(ReadFile(dir.path() / "absent").status().code(), absl::StatusCode::kNotFound);
  EXPECT_EQ(ReadFile(dir.path()).status().code(), absl::StatusCode::kInvalidArgument);
}

// A token file's one line, stripped; an empty or multi-line file, one with a byte no
// header can carry, or none, is refused with the flag's name in the message.
TEST(ReadTokenFile, StripsOneLineAndRefusesTheRest) {
  TempDir dir;
  const auto write = [&](const std::string& name, const std::string& text) {
    const fs::path p = dir.path() / name;
    EXPECT_TRUE(WriteFileAtomically(p, text).ok());
    return p;
  };
  auto token = ReadTokenFile(write("ok", "  s3cret\n"), "--token-file");
  ASSERT_TRUE(token.ok()) << token.status();
  EXPECT_EQ(*token, "s3cret");
  for (const auto& [name, text, why] :
       {std::tuple{"empty", " \n", "is empty"}, std::tuple{"two", "a\nb\n", "more than one line"},
        std::tuple{"tab", "ab\tcd\n", "printable ASCII"},
        std::tuple{"utf8", "caf\xc3\xa9", "at offset 3"}}) {
    auto refused = ReadTokenFile(write(name, text), "--token-file");
    EXPECT_EQ(refused.status().code(), absl::StatusCode::kInvalidArgument) << name;
    EXPECT_NE(refused.status().message().find(why), std::string::npos) << refused.status();
    EXPECT_NE(refused.status().message().find("--token-file"), std::string::npos);
  }
  auto absent = ReadTokenFile(dir.path() / "absent", "--auth-token-file");
  EXPECT_EQ(absent.status().code(), absl::StatusCode::kNotFound);
  EXPECT_EQ(absent.status().message().rfind("--auth-token-file: ", 0), 0u) << absent.status();
}

}  // namespace
}  // namespace potamoi::data
