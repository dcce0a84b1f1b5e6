// Unit tests of wingman-train's command line (service/tools/train_cli.h).
#include <gtest/gtest.h>

#include <string>
#include <vector>

#include "service/tools/train_cli.h"

namespace wingman::tools {
namespace {

using Args = std::vector<std::string>;

TEST(ParseTrainCommandLineTest, SequencesImagesAndOptions) {
  absl::StatusOr<TrainCommandLine> cl = ParseTrainCommandLine(
      Args{"--out",   "m.pb",         "seq_a",     "--every=3",       "--images",
           "imgs",    "--boxes",      "b.txt",     "seq_b",           "--template-cells",
           "32",      "--scales",     "0.9,1,1.1", "--padding",       "1.5",
           "--quiet", "--self-check", "0",         "--search-scales", "3"});
  ASSERT_TRUE(cl.ok()) << cl.status();
  EXPECT_FALSE(cl->help);
  EXPECT_EQ(cl->out, "m.pb");
  EXPECT_EQ(cl->sequences, (std::vector<std::string>{"seq_a", "seq_b"}));
  ASSERT_EQ(cl->images.size(), 1u);
  EXPECT_EQ(cl->images[0].images, "imgs");
  EXPECT_EQ(cl->images[0].boxes, "b.txt");
  EXPECT_EQ(cl->train.every, 3);
  EXPECT_EQ(cl->train.template_cells, 32);
  EXPECT_EQ(cl->train.scales, (std::vector<float>{0.9f, 1.f, 1.1f}));
  EXPECT_FLOAT_EQ(cl->train.padding, 1.5f);
  EXPECT_EQ(cl->train.self_check_searches, 0);
  EXPECT_EQ(cl->train.search.num_scales, 3);
  EXPECT_TRUE(cl->quiet);
}

TEST(ParseTrainCommandLineTest, DefaultsAreTheTrainingOptions) {
  absl::StatusOr<TrainCommandLine> cl = ParseTrainCommandLine(Args{"--out", "m.pb", "seq"});
  ASSERT_TRUE(cl.ok()) << cl.status();
  const DetectorTrainOptions defaults;
  EXPECT_EQ(cl->train.every, defaults.every);
  EXPECT_EQ(cl->train.template_cells, defaults.template_cells);
  EXPECT_EQ(cl->train.scales, defaults.scales);
  EXPECT_FALSE(cl->quiet);
  // --help needs nothing else and documents the defaults.
  cl = ParseTrainCommandLine(Args{"--help", "--bogus"});
  ASSERT_TRUE(cl.ok());
  EXPECT_TRUE(cl->help);
  const std::string usage = TrainUsage();
  for (const char* flag : {"--out", "--images", "--boxes", "--every", "--template-cells",
                           "--scales", "--self-check", "Exit status"}) {
    EXPECT_NE(usage.find(flag), std::string::npos) << flag;
  }
  EXPECT_NE(usage.find("[24]"), std::string::npos);  // the template_cells default
}

TEST(ParseTrainCommandLineTest, RejectsBadCommandLines) {
  const std::vector<Args> bad = {
      {},                                                 // nothing
      {"seq"},                                            // no --out
      {"--out", "m.pb"},                                  // no training data
      {"--out", "m.pb", "seq", "--bogus", "1"},           // unknown flag
      {"--out", "m.pb", "seq", "--every"},                // missing value
      {"--out", "--every", "2", "seq"},                   // a flag is not a value
      {"--out=", "seq"},                                  // empty value
      {"--out", "m.pb", "seq", "--every", "0"},           // Validate(): >= 1
      {"--out", "m.pb", "seq", "--every", "two"},         // not a number
      {"--out", "m.pb", "seq", "--scales", "1,,2"},       // empty scale
      {"--out", "m.pb", "seq", "--scales", "9"},          // Validate(): in [0.25, 4]
      {"--out", "m.pb", "seq", "--template-cells", "4"},  // Validate(): in [8, 256]
      {"--out", "m.pb", "seq", "--search-scales", "4"},   // Validate(): odd
      {"--out", "m.pb", "--images", "imgs"},              // --images without --boxes
      {"--out", "m.pb", "--boxes", "b.txt", "seq"},       // --boxes without --images
  };
  for (const Args& args : bad) {
    std::string joined;
    for (const std::string& a : args) joined += a + " ";
    EXPECT_EQ(ParseTrainCommandLine(args).status().code(), absl::StatusCode::kInvalidArgument)
        << joined;
  }
}

}  // namespace
}  // namespace wingman::tools
