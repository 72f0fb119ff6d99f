// The YAML configuration: the examples shipped with every board parse and validate; bad input is
// an error naming the file, the line and the key.
#include "nasion/firmware/Config.hpp"

#include <gtest/gtest.h>

#include <fstream>
#include <sstream>
#include <string>

#include "nasion/board/Board.hpp"

namespace nasion::firmware {
namespace {

std::string errorOf(std::string_view yaml) {
  auto c = parseConfig(yaml, "test.yaml");
  if (!c.ok()) return c.error().message;
  auto v = validate(*c);
  return v.ok() ? std::string() : v.error().message;
}

TEST(Config, EveryBoardsExampleParsesAndValidates) {
  for (std::size_t i = 0; i < board::boardCount(); ++i) {
    const std::string name(board::boardAt(i).name);
    const std::string path = std::string(NASION_SOURCE_DIR) + "/board/" + name + "/nasion.yaml";
    auto c = loadConfig(path);
    ASSERT_TRUE(c.ok()) << c.error().message;
    EXPECT_EQ(c->board, name);
    auto v = validate(*c);
    EXPECT_TRUE(v.ok()) << v.error().message;
  }
}

TEST(Config, TheLoopbackExampleSetsWhatItSays) {
  auto c = loadConfig(std::string(NASION_SOURCE_DIR) + "/board/loopback/nasion.yaml");
  ASSERT_TRUE(c.ok()) << c.error().message;
  EXPECT_EQ(c->input.replayDir, "build/demo-session");
  EXPECT_EQ(c->tracker.method, track::Method::Fused);
  EXPECT_EQ(c->tracker.subset, landmarks::Subset::EyesNoseBrowsMouth);
  EXPECT_EQ(c->gpio.backend, GpioBackendKind::Sim);
  EXPECT_EQ(c->gpio.targetCheck, TargetCheck::OnTracking);
  EXPECT_EQ(c->gpio.trigger.debounceNs, 200'000);
  EXPECT_DOUBLE_EQ(c->state.maxCoastS, 0.3);
}

TEST(Config, ValuesAreRead) {
  auto c = parseConfig(
      "source: {replay: /tmp/s, fast: true}\n"
      "tracker:\n  method: depth-phm\n  landmarks: all\n  gates: {max_jump_mm: 12.5}\n"
      "gpio:\n  backend: none\n  interlock: {target_in_head_mm: [1, -2, 30.5]}\n"
      "dds: {domain: 7}\n",
      "t.yaml");
  ASSERT_TRUE(c.ok()) << c.error().message;
  EXPECT_TRUE(c->input.fast);
  EXPECT_EQ(c->tracker.method, track::Method::DepthPhm);
  EXPECT_EQ(c->tracker.subset, landmarks::Subset::All);
  EXPECT_DOUBLE_EQ(c->tracker.maxJumpMm, 12.5);
  EXPECT_EQ(c->gpio.backend, GpioBackendKind::None);
  EXPECT_DOUBLE_EQ(c->gpio.interlock.targetInHeadMm.z(), 30.5);
  EXPECT_EQ(c->ddsDomain, 7u);
}

TEST(Config, AMisspeltKeyIsAnErrorWithItsLine) {
  const std::string e = errorOf("board: loopback\ntracker:\n  iteratons: 4\n");
  EXPECT_NE(e.find("test.yaml:3:"), std::string::npos) << e;
  EXPECT_NE(e.find("key 'tracker.iteratons': unknown key"), std::string::npos) << e;
}

// yaml-cpp keeps a repeated key and the last value won, silently: in a file that sets the
// interlock's limits, the first of two settings would be ignored.
TEST(Config, ADuplicateKeyIsAnErrorWithBothLines) {
  const std::string e = errorOf("board: loopback\ntracker:\n  iterations: 4\n  iterations: 9\n");
  EXPECT_NE(e.find("test.yaml:4:"), std::string::npos) << e;
  EXPECT_NE(e.find("key 'tracker.iterations': appears twice, on line 3 and line 4"),
            std::string::npos)
      << e;
  const std::string sections = errorOf("tracker: {iterations: 4}\nboard: loopback\ntracker: {}\n");
  EXPECT_NE(sections.find("key 'tracker': appears twice, on line 1 and line 3"), std::string::npos)
      << sections;
  const std::string top = errorOf("board: loopback\nboard: loopback\n");
  EXPECT_NE(top.find("key 'board': appears twice, on line 1 and line 2"), std::string::npos) << top;
}

TEST(Config, WrongTypesAndRangesNameTheKey) {
  EXPECT_NE(
      errorOf("tracker: {iterations: many}\n").find("'tracker.iterations': expected a number"),
      std::string::npos);
  EXPECT_NE(errorOf("tracker: {iterations: 2.5}\n").find("expected a whole number"),
            std::string::npos);
  EXPECT_NE(errorOf("tracker: {iterations: 500}\n").find("outside [1, 50]"), std::string::npos);
  EXPECT_NE(errorOf("source: {fast: maybe}\n").find("'source.fast': expected true or false"),
            std::string::npos);
  EXPECT_NE(errorOf("gpio: {backend: serial}\n").find("expected one of sim, libgpiod, none"),
            std::string::npos);
  EXPECT_NE(errorOf("tracker: {method: kalman}\n").find("'tracker.method'"), std::string::npos);
  EXPECT_NE(errorOf("gpio: {interlock: {target_in_head_mm: [1, 2]}}\n").find("expected [x, y, z]"),
            std::string::npos);
  EXPECT_NE(errorOf("tracker: {gates: {max_jump_mm: .nan}}\n").find("expected a number"),
            std::string::npos);
  EXPECT_NE(errorOf("tracker: 3\n").find("'tracker': expected a mapping"), std::string::npos);
}

TEST(Config, SyntaxErrorsGiveTheLine) {
  const std::string e = errorOf("board: loopback\nsource: {replay: x\n");
  EXPECT_NE(e.find("test.yaml:"), std::string::npos) << e;
}

TEST(Config, ValidationCatchesImpossibleCombinations) {
  EXPECT_NE(errorOf("board: pdp-11\nsource: {replay: x}\n").find("unknown board 'pdp-11'"),
            std::string::npos);
  EXPECT_NE(errorOf("board: loopback\n").find("key 'source'"), std::string::npos);
  EXPECT_NE(
      errorOf("source: {replay: x, master_serial: a, subordinate_serial: b}\n").find("not both"),
      std::string::npos);
  EXPECT_NE(errorOf("board: raspberry-pi-5\nsource: {master_serial: a, subordinate_serial: a}\n")
                .find("the same device"),
            std::string::npos);
  EXPECT_NE(errorOf("board: raspberry-pi-5\nsource: {master_serial: a, subordinate_serial: b, "
                    "fast: true}\n")
                .find("'source.fast'"),
            std::string::npos);
  EXPECT_NE(errorOf("source: {replay: x}\ngpio: {backend: libgpiod}\n").find("no GPIO chip"),
            std::string::npos);
  EXPECT_NE(errorOf("source: {replay: x}\ngpio: {led: {line: TMS_TRIGGER}}\n")
                .find("'gpio.led.line': line 'TMS_TRIGGER' is already the gpio.trigger.line"),
            std::string::npos);
}

TEST(Config, DeepNestingIsRefusedBeforeParsing) {
  const std::string deep = "board: " + std::string(10000, '[') + std::string(10000, ']') + "\n";
  const std::string e = errorOf(deep);
  EXPECT_NE(e.find("nested more than 32 levels"), std::string::npos) << e;
}

TEST(Config, OneMaxCoastSettingForTheTrackerAndTheStateMachine) {
  const ApplianceConfig d;
  EXPECT_DOUBLE_EQ(d.tracker.maxCoastS, d.state.maxCoastS);
  auto c = parseConfig("source: {replay: x}\nstate: {max_coast_s: 0.4}\n", "t.yaml");
  ASSERT_TRUE(c.ok()) << c.error().message;
  EXPECT_DOUBLE_EQ(c->state.maxCoastS, 0.4);
  EXPECT_DOUBLE_EQ(c->tracker.maxCoastS, 0.4);
  EXPECT_TRUE(validate(*c).ok());
  EXPECT_NE(errorOf("tracker: {max_coast_s: 0.5}\n").find("'tracker.max_coast_s': unknown key"),
            std::string::npos);
  ApplianceConfig byHand = replayDefaults("x");
  byHand.tracker.maxCoastS = 1.0;
  EXPECT_FALSE(validate(byHand).ok());
}

// firmware/README.md's table of keys is the parser's table (`nasion run --print-config-keys`).
TEST(Config, TheReadmeTableIsTheParsersTable) {
  std::ifstream f(std::string(NASION_SOURCE_DIR) + "/firmware/README.md");
  ASSERT_TRUE(f) << "firmware/README.md";
  std::stringstream text;
  text << f.rdbuf();
  const std::string readme = text.str();
  const std::string begin = "<!-- config-keys: begin -->\n", end = "<!-- config-keys: end -->";
  const std::size_t b = readme.find(begin), e = readme.find(end);
  ASSERT_NE(b, std::string::npos);
  ASSERT_NE(e, std::string::npos);
  EXPECT_EQ(readme.substr(b + begin.size(), e - b - begin.size()), configKeysMarkdown())
      << "regenerate the table with `nasion run --print-config-keys`";
}

// Each key of the table, written at the default the table shows, parses.
TEST(Config, EveryKeyParsesAtItsDocumentedDefault) {
  std::istringstream table(configKeysMarkdown());
  std::string row;
  std::size_t checked = 0;
  while (std::getline(table, row)) {
    if (!row.starts_with("| `")) continue;
    const std::size_t k0 = 3, k1 = row.find('`', k0);
    const std::string key = row.substr(k0, k1 - k0);
    // Columns: key | values | default | meaning.
    std::size_t col = row.find(" | ", k1);
    col = row.find(" | ", col + 3);
    const std::size_t d0 = col + 3, d1 = row.find(" | ", d0);
    const std::string def = row.substr(d0, d1 - d0);
    if (def.size() < 2 || def.front() != '`' || def.find('<') != std::string::npos) continue;
    std::string yaml, close;
    std::size_t from = 0;
    for (std::size_t dot = key.find('.'); dot != std::string::npos; dot = key.find('.', from)) {
      yaml += key.substr(from, dot - from) + ": {";
      close += "}";
      from = dot + 1;
    }
    yaml += key.substr(from) + ": " + def.substr(1, def.size() - 2) + close + "\n";
    auto c = parseConfig(yaml, "t.yaml");
    ASSERT_TRUE(c.ok()) << yaml << c.error().message;
    ++checked;
  }
  EXPECT_GE(checked, 30u);
}

TEST(Config, ReplayDefaultsNeedNoFile) {
  const ApplianceConfig c = replayDefaults("/tmp/session");
  EXPECT_TRUE(validate(c).ok());
  EXPECT_EQ(c.board, "loopback");
  EXPECT_EQ(c.gpio.targetCheck, TargetCheck::OnTracking);
}

}  // namespace
}  // namespace nasion::firmware
