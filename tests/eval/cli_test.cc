#include "bench/eval/cli.h"

#include <gtest/gtest.h>

#include <string>
#include <vector>

namespace wingman::eval {
namespace {

using Args = std::vector<std::string>;

TEST(ParseCommandLineTest, ParsesAllFlags) {
  absl::StatusOr<CommandLine> cl = ParseCommandLine(
      Args{"--data", "/d", "--seq", "a", "--trackers", "wingman,csrt,kcf", "--out", "/o"});
  ASSERT_TRUE(cl.ok()) << cl.status();
  EXPECT_FALSE(cl->help);
  EXPECT_EQ(cl->options.data_dir, "/d");
  EXPECT_EQ(cl->options.out_dir, "/o");
  EXPECT_EQ(cl->options.sequences, (Args{"a"}));
  EXPECT_EQ(cl->options.trackers, (Args{"wingman", "csrt", "kcf"}));
}

TEST(ParseCommandLineTest, SequencesByCommaListAndRepeatedFlag) {
  absl::StatusOr<CommandLine> cl =
      ParseCommandLine(Args{"--data", "/d", "--seq", "a,b", "--seq", "c", "--seq=d", "--out=/o"});
  ASSERT_TRUE(cl.ok()) << cl.status();
  EXPECT_EQ(cl->options.sequences, (Args{"a", "b", "c", "d"}));
  EXPECT_EQ(cl->options.out_dir, "/o");
  EXPECT_EQ(cl->options.trackers, (Args{"wingman"}));  // the default
}

TEST(ParseCommandLineTest, Starts) {
  absl::StatusOr<CommandLine> cl = ParseCommandLine(Args{"--data", "/d", "--out", "/o"});
  ASSERT_TRUE(cl.ok()) << cl.status();
  EXPECT_EQ(cl->options.starts, 1);  // the default: the ground truth only
  cl = ParseCommandLine(Args{"--data", "/d", "--starts", "6", "--out", "/o"});
  ASSERT_TRUE(cl.ok()) << cl.status();
  EXPECT_EQ(cl->options.starts, 6);
  cl = ParseCommandLine(Args{"--data", "/d", "--starts=99", "--out", "/o"});
  ASSERT_TRUE(cl.ok()) << cl.status();
  EXPECT_EQ(cl->options.starts, 99);
  for (const char* bad : {"0", "-2", "100", "3.5", "six", ""}) {
    const absl::Status s =
        ParseCommandLine(Args{"--data", "/d", "--out", "/o", std::string("--starts=") + bad})
            .status();
    EXPECT_EQ(s.code(), absl::StatusCode::kInvalidArgument) << bad;
    EXPECT_NE(s.message().find("--starts"), std::string::npos) << s;
  }
  EXPECT_NE(Usage().find("--starts N"), std::string::npos);
}

TEST(ParseCommandLineTest, HelpNeedsNothingElse) {
  absl::StatusOr<CommandLine> cl = ParseCommandLine(Args{"--help"});
  ASSERT_TRUE(cl.ok());
  EXPECT_TRUE(cl->help);
  EXPECT_NE(Usage().find("--trackers"), std::string::npos);
  EXPECT_NE(Usage().find("mosse"), std::string::npos);
}

TEST(ParseCommandLineTest, RejectsBadCommandLines) {
  const std::vector<Args> bad = {
      {"--data", "/d"},                                  // no --out
      {"--out", "/o"},                                   // no --data
      {"--data", "/d", "--out"},                         // --out without value
      {"--data", "/d", "--out", "/o", "--bogus", "x"},   // unknown flag
      {"--data", "/d", "--out", "/o", "stray"},          // positional argument
      {"--data", "/d", "--out", "/o", "--seq", "a,,b"},  // empty name
      {"--data", "/d", "--out", "/o", "--trackers="},    // empty value
  };
  for (const Args& args : bad) {
    EXPECT_EQ(ParseCommandLine(args).status().code(), absl::StatusCode::kInvalidArgument)
        << args.size() << " args, last " << args.back();
  }
}

}  // namespace
}  // namespace wingman::eval
