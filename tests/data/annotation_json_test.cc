#include "data/annotation_json.h"

#include <string>

#include "gmock/gmock.h"
#include "gtest/gtest.h"
#include "tests/data/sample_fixtures.h"

namespace potamoi::data {
namespace {

using ::testing::HasSubstr;
using ::testing::StartsWith;
using Json = nlohmann::ordered_json;

TEST(AnnotationJson, RoundTripsThroughText) {
  const Annotation a = testing::MakeAnnotation();
  absl::StatusOr<std::string> text = SerializeAnnotation(a);
  ASSERT_TRUE(text.ok()) << text.status();
  absl::StatusOr<Annotation> back = ParseAnnotation(*text);
  ASSERT_TRUE(back.ok()) << back.status();
  EXPECT_EQ(*back, a);
  // Serialising again gives identical bytes.
  EXPECT_EQ(*SerializeAnnotation(*back), *text);
}

TEST(AnnotationJson, RoundTripsWithoutObjectsQueryOrTargets) {
  Annotation a = testing::MakeAnnotation();
  a.objects.clear();
  a.query.reset();
  a.targets.clear();
  a.mask = EmptyMask(6, 8);
  const Json j = AnnotationToJson(a);
  EXPECT_FALSE(j.contains("objects"));
  EXPECT_FALSE(j.contains("query"));
  absl::StatusOr<Annotation> back = AnnotationFromJson(j);
  ASSERT_TRUE(back.ok()) << back.status();
  EXPECT_EQ(*back, a);
}

TEST(AnnotationJson, WritesDocumentedKeyOrderAndCompressedCounts) {
  const Json j = AnnotationToJson(testing::MakeAnnotation());
  std::vector<std::string> keys;
  for (const auto& [k, v] : j.items()) keys.push_back(k);
  EXPECT_EQ(keys, (std::vector<std::string>{"id", "frame", "split", "prompt", "sentence_pattern",
                                            "query_type", "waterway", "lighting", "image_size",
                                            "targets", "mask", "objects", "query"}));
  EXPECT_EQ(j["image_size"], Json::array({6, 8}));
  EXPECT_EQ(j["split"], "val");
  EXPECT_TRUE(j["targets"][0]["mask"]["counts"].is_string());
  EXPECT_EQ(j["targets"][1]["category"], "pleasure_boat");
  EXPECT_EQ(j["query"].dump(),
            R"({"category":"boat","color":"red","motion":"approaching","max_distance_m":30.0,)"
            R"("superlative":"nearest","count":2})");
  // Floats are written in their shortest form, not as widened doubles.
  EXPECT_EQ(j["objects"][0]["distance_m"].dump(), "21.3");
}

TEST(AnnotationJson, AcceptsListCounts) {
  Json j = AnnotationToJson(testing::MakeAnnotation());
  const Annotation a = testing::MakeAnnotation();
  j["targets"][0]["mask"]["counts"] = a.targets[0].mask.counts;
  absl::StatusOr<Annotation> back = AnnotationFromJson(j);
  ASSERT_TRUE(back.ok()) << back.status();
  EXPECT_EQ(back->targets[0].mask, a.targets[0].mask);
}

TEST(AnnotationJson, RleJsonForm) {
  const RleMask m{3, 4, {2, 5, 4, 1}};
  EXPECT_EQ(RleToJson(m).dump(), R"({"size":[3,4],"counts":"254L"})");
  absl::StatusOr<RleMask> back = RleFromJson(Json::parse(R"({"size":[3,4],"counts":[2,5,4,1]})"));
  ASSERT_TRUE(back.ok()) << back.status();
  EXPECT_EQ(*back, m);
}

// Applies `edit` to a valid annotation's JSON and expects an error mentioning `message`.
void ExpectFieldError(void (*edit)(Json&), const std::string& message) {
  Json j = AnnotationToJson(testing::MakeAnnotation());
  edit(j);
  absl::StatusOr<Annotation> r = AnnotationFromJson(j);
  ASSERT_FALSE(r.ok()) << message;
  EXPECT_EQ(r.status().code(), absl::StatusCode::kInvalidArgument) << message;
  EXPECT_THAT(std::string(r.status().message()), HasSubstr(message));
}

TEST(AnnotationJson, ValidationErrorsNameTheField) {
  ExpectFieldError([](Json& j) { j.erase("prompt"); }, "prompt: missing");
  ExpectFieldError([](Json& j) { j["id"] = 7; }, "id: expected a string, got number");
  ExpectFieldError([](Json& j) { j["id"] = "a/b"; }, "id: invalid id 'a/b'");
  ExpectFieldError([](Json& j) { j["split"] = "dev"; }, "split: unknown value 'dev'");
  ExpectFieldError([](Json& j) { j["waterway"] = "sea"; }, "waterway: unknown value 'sea'");
  ExpectFieldError([](Json& j) { j["image_size"] = Json::array({6}); },
                   "image_size: expected [height, width]");
  ExpectFieldError([](Json& j) { j["targets"] = "none"; }, "targets: expected a list, got string");
  ExpectFieldError(
      [](Json& j) {
        j["targets"][1]["box"] = Json::array({1, 2, 3});
      },
      "targets[1].box: expected [x1, y1, x2, y2] (4 numbers), got 3 elements");
  ExpectFieldError([](Json& j) { j["targets"][0]["instance"] = 1.5; },
                   "targets[0].instance: expected an integer");
  ExpectFieldError([](Json& j) { j["targets"][0]["category"] = "submarine"; },
                   "targets[0].category: unknown value 'submarine'");
  ExpectFieldError(
      [](Json& j) { j["targets"][1]["mask"]["counts"] = "2p"; },
      "targets[1].mask.counts: RLE counts string: invalid character 0x70 at position 1");
  ExpectFieldError(
      [](Json& j) {
        j["targets"][0]["mask"]["counts"] = Json::array({1, 2});
      },
      "targets[0].mask.counts: RLE counts sum to 3, expected 48");
  ExpectFieldError(
      [](Json& j) {
        j["targets"][0]["mask"]["counts"] = Json::array({1, -2});
      },
      "targets[0].mask.counts[1]: run length -2 outside");
  ExpectFieldError(
      [](Json& j) {
        j["mask"]["size"] = Json::array({8, 6});
      },
      "mask.size: expected [6, 8] (image_size), got [8, 6]");
  ExpectFieldError([](Json& j) { j["mask"]["counts"] = "0`1"; },  // {0, 48}: all foreground
                   "mask: is not the union of the target masks");
  ExpectFieldError([](Json& j) { j["objects"][1]["visible"] = "no"; },
                   "objects[1].visible: expected true or false");
  ExpectFieldError([](Json& j) { j["query"]["size"] = "huge"; },
                   "query.size: unknown value 'huge'");
  ExpectFieldError([](Json& j) { j["query"]["count"] = -1; }, "query.count: must be >= 0");
  // Beyond int: refused, not wrapped (2^32 used to read as 0, "every match").
  ExpectFieldError([](Json& j) { j["query"]["count"] = int64_t{1} << 32; },
                   "query.count: expected a 32-bit int, got 4294967296");
  ExpectFieldError([](Json& j) { j["objects"][0]["instance"] = (int64_t{1} << 32) + 5; },
                   "objects[0].instance: expected a 32-bit int, got 4294967301");
}

TEST(AnnotationJson, ParseReportsSyntaxErrors) {
  absl::StatusOr<Annotation> r = ParseAnnotation("{\"id\": ");
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_THAT(std::string(r.status().message()), StartsWith("annotation JSON: "));
}

TEST(AnnotationJson, SerializeRejectsInvalidUtf8) {
  Annotation a = testing::MakeAnnotation();
  a.prompt = "bad \xff byte";
  EXPECT_EQ(SerializeAnnotation(a).status().code(), absl::StatusCode::kInvalidArgument);
}

TEST(AnnotationJson, IdsAreRestricted) {
  EXPECT_TRUE(IsValidId("000042_1-b"));
  EXPECT_FALSE(IsValidId(""));
  EXPECT_FALSE(IsValidId("../x"));
  EXPECT_FALSE(IsValidId("a b"));
  // WaterScenes frames are named by their timestamps; a dot may not lead.
  EXPECT_TRUE(IsValidId("1664246698.44130"));
  EXPECT_TRUE(IsValidId("1664246698.44130_0"));
  EXPECT_FALSE(IsValidId("."));
  EXPECT_FALSE(IsValidId(".."));
  EXPECT_FALSE(IsValidId(".hidden"));
  EXPECT_FALSE(IsValidId("a/.."));
}

}  // namespace
}  // namespace potamoi::data
