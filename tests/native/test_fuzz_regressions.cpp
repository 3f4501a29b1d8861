// Inputs on which a libFuzzer harness (tests/fuzz) once found a fault, kept in
// tests/fixtures/fuzz/<harness>/: each is now refused with the reader's own error, and the
// error says what and where. (ctest in the fuzz build also replays every one of them
// through its harness under ASan and UBSan.)
#include <gtest/gtest.h>

#include <fstream>
#include <sstream>
#include <string>

#include "../fuzz/fuzz_text_spec.h"
#include "base/error.h"
#include "error_of.h"
#include "model/model_file.h"
#include "tokens/tokenizer.h"

namespace dancelm {
namespace {

std::string regression_path(const std::string& harness, const std::string& name) {
  return std::string(DANCELM_FIXTURES) + "/fuzz/" + harness + "/" + name;
}

std::string regression_input(const std::string& harness, const std::string& name) {
  const std::string path = regression_path(harness, name);
  std::ifstream in(path, std::ios::binary);
  EXPECT_TRUE(in) << "missing " << path;
  std::ostringstream bytes;
  bytes << in.rdbuf();
  return bytes.str();
}

// fuzz_text: an unknown conditioning group in the text form was refused without the
// "text: ... at byte N" that every other text error carries.
TEST(FuzzRegressions, TextWithAnUnknownConditionGroupSaysWhere) {
  const std::string input =
      regression_input("fuzz_text", "crash-65a9a4f00b68b0e988d3f7647c84c4f0dc7555e1");
  ASSERT_FALSE(input.empty());
  const Tokenizer tokenizer(fuzz::text_spec(fuzz::text_bins(static_cast<uint8_t>(input[0]))));
  const std::string message = error_of([&] { tokenizer.from_text(input.substr(1)); });
  EXPECT_EQ(
      message.rfind("text: '<s/urce:cmu>' at byte 48: unknown conditioning group 's/urce'", 0), 0u)
      << message;
}

// fuzz_model_file, from a frame-level seed (format version 2, frame-tiny narrowed): a
// tokenizer spec naming a joint that is not an SMPL joint ('left_shoulder ', a space
// added) was refused by the joint lookup's own message, which names neither the file nor
// the field.
TEST(FuzzRegressions, ModelFileWithAnUnknownTokenizerJointNamesTheFile) {
  const std::string path =
      regression_path("fuzz_model_file", "crash-db54d13950ac4ce9f44c3f7e21588fdfa296b80c");
  ASSERT_FALSE(regression_input("fuzz_model_file", "crash-db54d13950ac4ce9f44c3f7e21588fdfa296b80c")
                   .empty());
  const std::string message = error_of([&] { read_model_file(path); });
  EXPECT_EQ(
      message.rfind(
          path + " (tokenizer): joints: unknown SMPL joint 'left_shoulder ' (valid: pelvis, ", 0),
      0u)
      << message;
}

// fuzz_model_file: a number in the tokenizer spec too large for a double ('lo':
// -3.1e308141592653589793) made the JSON parser throw out_of_range, which the spec reader
// did not catch: not a dancelm::Error, so it escaped as a crash.
TEST(FuzzRegressions, ModelFileWithAnOverflowingNumberInTheTokenizerSpecIsRefused) {
  const std::string path =
      regression_path("fuzz_model_file", "crash-e4e08a9616439498312a37ee12a440d858395249");
  ASSERT_FALSE(regression_input("fuzz_model_file", "crash-e4e08a9616439498312a37ee12a440d858395249")
                   .empty());
  const std::string message = error_of([&] { read_model_file(path); });
  EXPECT_EQ(
      message.rfind(
          path +
              " (tokenizer): tokenizer spec is not valid JSON ([json.exception.out_of_range.406] "
              "number overflow parsing '-3.1e308141592653589793'",
          0),
      0u)
      << message;
}

// Found by `scripts/fuzz.sh --seconds 600`: a tokenizer spec whose 'bins' is the float
// 6.67e92 was converted to int by the JSON library, which UBSan reported as undefined
// behaviour; integer fields are now checked to be integers in range first.
TEST(FuzzRegressions, ModelFileWithAFloatForAnIntegerTokenizerFieldIsRefused) {
  const std::string name = "crash-9874914b1ae76d85a9f6e44e9e134369593a5f56";
  const std::string path = regression_path("fuzz_model_file", name);
  ASSERT_FALSE(regression_input("fuzz_model_file", name).empty());
  const std::string message = error_of([&] { read_model_file(path); });
  EXPECT_EQ(message, path +
                         " (tokenizer): tokenizer spec field 'bins' must be an integer from 1 to "
                         "1048576, got 6.666666666666666e+92")
      << message;
}

}  // namespace
}  // namespace dancelm
