#include <gtest/gtest.h>

#include <fstream>
#include <set>
#include <sstream>
#include <string>

#include "nasion/board/Board.hpp"

namespace nasion::board {
namespace {

TEST(Boards, EveryBoardValidatesAndItsProfileExists) {
  ASSERT_EQ(boardCount(), 4u);
  std::set<std::string_view> names;
  for (std::size_t i = 0; i < boardCount(); ++i) {
    const BoardSpec& b = boardAt(i);
    EXPECT_TRUE(validate(b)) << b.name;
    EXPECT_TRUE(names.insert(b.name).second) << "duplicate board " << b.name;
    EXPECT_EQ(findBoard(b.name), &b);
    std::ifstream in(std::string(NASION_TEST_DATA_DIR) + "/../../board/" +
                     std::string(b.ddsProfile));
    ASSERT_TRUE(in) << b.ddsProfile;
    std::stringstream s;
    s << in.rdbuf();
    EXPECT_NE(s.str().find("<CycloneDDS"), std::string::npos) << b.ddsProfile;
    EXPECT_NE(s.str().find("<LeaseDuration>1s</LeaseDuration>"), std::string::npos) << b.ddsProfile;
    // A dead process cannot hold the interlock high only where the relay has a heartbeat to
    // watch, and the clinical mode needs the operator's pedal: every board has both lines.
    EXPECT_FALSE(b.heartbeatLine.empty()) << b.name;
    EXPECT_FALSE(b.confirmLine.empty()) << b.name;
  }
  EXPECT_EQ(findBoard("no-such-board"), nullptr);
}

TEST(Boards, ValidateRejectsBrokenTables) {
  BoardSpec b = *findBoard("raspberry-pi-5");
  ASSERT_TRUE(validate(b));
  BoardSpec sameLine = b;
  sameLine.ledLine = sameLine.interlockLine;  // one line, two roles
  EXPECT_FALSE(validate(sameLine));
  BoardSpec badCpu = b;
  ASSERT_EQ(badCpu.threads[2].thread, ThreadId::Track);
  badCpu.threads[2].cpu = 4;  // a Pi 5 has CPUs 0-3
  EXPECT_FALSE(validate(badCpu));
  BoardSpec otherOrder = b;
  std::swap(otherOrder.threads[0], otherOrder.threads[1]);
  EXPECT_TRUE(validate(otherOrder)) << "threads are keyed by ThreadId, not by position";
  EXPECT_EQ(placement(otherOrder, ThreadId::Track).cpu, placement(b, ThreadId::Track).cpu);
  BoardSpec twice = b;
  twice.threads[1].thread = twice.threads[0].thread;  // one thread twice, another missing
  EXPECT_FALSE(validate(twice));
  BoardSpec noTrigger = b;
  noTrigger.triggerLine = "";
  EXPECT_FALSE(validate(noTrigger));
}

}  // namespace
}  // namespace nasion::board
