// engine/post/prompt_words: the lexer and matchers both prompt checks read prompts with.
#include "engine/post/prompt_words.h"

#include <array>
#include <string>
#include <vector>

#include "gtest/gtest.h"

namespace potamoi::engine::post {
namespace {

// Words as themselves, numbers as "#<value>".
std::vector<std::string> Spelled(std::string_view prompt) {
  std::vector<std::string> out;
  for (const PromptToken& t : LexPrompt(prompt))
    out.push_back(t.number() ? "#" + std::to_string(t.value) : t.word);
  return out;
}

TEST(LexPrompt, WordsNumbersAndSeparators) {
  EXPECT_EQ(Spelled("Within 30m, at 2.5 M/S!"),
            (std::vector<std::string>{"within", "#30.000000", "m", "at", "#2.500000", "m/s"}));
  // One decimal point per number; a trailing one is a separator.
  EXPECT_EQ(Spelled("1.5.5 12."),
            (std::vector<std::string>{"#1.500000", "#5.000000", "#12.000000"}));
  EXPECT_EQ(Spelled("left-most /right/ a/ /b"),
            (std::vector<std::string>{"left", "most", "right", "a", "b"}));
  EXPECT_EQ(Spelled("007"), (std::vector<std::string>{"#7.000000"}));
  EXPECT_TRUE(Spelled("").empty());
  EXPECT_TRUE(Spelled(" \t\n,.!?-\xc3\xa9\xe2\x80\x9c").empty());  // non-ASCII separates too
  // A number too long for a float is a separator, not infinity.
  EXPECT_EQ(Spelled("within " + std::string(60, '9') + " m"),
            (std::vector<std::string>{"within", "m"}));
}

TEST(PromptWords, Matchers) {
  const PromptTokens t = LexPrompt("the two boats on our left");
  EXPECT_TRUE(WordIs(t, 0, "the"));
  EXPECT_FALSE(WordIs(t, 6, "left"));  // past the end
  EXPECT_TRUE(WordsAt(t, 3, {"on", "our", "left"}));
  EXPECT_FALSE(WordsAt(t, 4, {"our", "left", "side"}));  // runs past the end
  EXPECT_TRUE(WordsBefore(t, 6, {"our", "left"}));
  EXPECT_FALSE(WordsBefore(t, 1, {"on", "the"}));  // starts before the first word
  const std::array<Words, 2> options = {Words{"boats"}, Words{"on", "our"}};
  EXPECT_TRUE(AnyBefore(t, 5, options));
  EXPECT_TRUE(AnyBefore(t, 3, options));  // "boats" ends at 3
  EXPECT_FALSE(AnyBefore(t, 4, options));
}

TEST(PromptWords, CountWord) {
  const PromptTokens t = LexPrompt("two 2 ten eleven 0 100 101 2.5 the");
  EXPECT_EQ(CountWord(t[0]), 2);
  EXPECT_EQ(CountWord(t[1]), 2);
  EXPECT_EQ(CountWord(t[2]), 10);
  EXPECT_EQ(CountWord(t[3]), 0);  // words only up to ten
  EXPECT_EQ(CountWord(t[4]), 0);
  EXPECT_EQ(CountWord(t[5]), 100);
  EXPECT_EQ(CountWord(t[6]), 0);
  EXPECT_EQ(CountWord(t[7]), 0);  // not a whole number
  EXPECT_EQ(CountWord(t[8]), 0);
}

TEST(PromptWords, TargetNounNumber) {
  EXPECT_EQ(TargetNounNumber("boat"), 1);
  EXPECT_EQ(TargetNounNumber("people"), -1);
  EXPECT_EQ(TargetNounNumber("dinghies"), -1);
  EXPECT_EQ(TargetNounNumber("crossing"), 0);
  EXPECT_EQ(TargetNounNumber("Boat"), 0);  // the lexer lower-cases; the list is lower-case
  EXPECT_EQ(TargetNounNumber(""), 0);
}

}  // namespace
}  // namespace potamoi::engine::post
