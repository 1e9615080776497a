#include "app/cli.hpp"

#include <gtest/gtest.h>

#include <sstream>

namespace sf::cli {
namespace {

ArgParser parser() {
  ArgParser p("prog [options]", "does things");
  p.option("scenario", "FILE", "scenario")
      .option("t", "SECONDS", "time", "0")
      .flag("json", "json output");
  return p;
}

TEST(ArgParser, ParsesOptionsFlagsAndDefaults) {
  ArgParser p = parser();
  std::ostringstream out;
  ASSERT_TRUE(p.parse({"--scenario", "a.json", "--json"}, out));
  EXPECT_EQ(p.get("scenario"), "a.json");
  EXPECT_DOUBLE_EQ(p.getDouble("t"), 0.0);
  EXPECT_TRUE(p.has("json"));
  ArgParser q = parser();
  ASSERT_TRUE(q.parse({"--scenario=b.json", "--t=2.5"}, out));
  EXPECT_EQ(q.get("scenario"), "b.json");
  EXPECT_DOUBLE_EQ(q.getDouble("t"), 2.5);
  EXPECT_FALSE(q.has("json"));
}

TEST(ArgParser, HelpIsPrintedAndStopsParsing) {
  ArgParser p = parser();
  std::ostringstream out;
  EXPECT_FALSE(p.parse({"--help"}, out));
  EXPECT_NE(out.str().find("usage: prog"), std::string::npos);
  EXPECT_NE(out.str().find("--scenario FILE"), std::string::npos);
  EXPECT_NE(out.str().find("(required)"), std::string::npos);
}

TEST(ArgParser, BadCommandLinesAreClearErrors) {
  std::ostringstream out;
  auto message = [&](std::vector<std::string> args) {
    ArgParser p = parser();
    try {
      p.parse(args, out);
      (void)p.getDouble("t");
    } catch (const UsageError& e) {
      return std::string(e.what());
    }
    return std::string();
  };
  EXPECT_NE(message({"--scenario", "a", "--bogus"}).find("unknown option --bogus"),
            std::string::npos);
  EXPECT_NE(message({"--t", "1"}).find("missing required option --scenario"), std::string::npos);
  EXPECT_NE(message({"--scenario"}).find("needs a value"), std::string::npos);
  EXPECT_NE(message({"--scenario", "a", "--t", "soon"}).find("not a number"), std::string::npos);
  EXPECT_NE(message({"--scenario", "a", "--json=1"}).find("takes no value"), std::string::npos);
  EXPECT_NE(message({"stray"}).find("unexpected argument"), std::string::npos);
}

TEST(ArgParser, NumberLists) {
  ArgParser p("prog", "");
  p.option("pose", "X,Y,Z", "pose", "");
  std::ostringstream out;
  ASSERT_TRUE(p.parse({"--pose", "1,-2.5,3"}, out));
  EXPECT_EQ(p.getDoubles("pose", 3), (std::vector<double>{1, -2.5, 3}));
  EXPECT_THROW(p.getDoubles("pose", 4), UsageError);
}

}  // namespace
}  // namespace sf::cli
