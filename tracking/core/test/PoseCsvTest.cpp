#include "nasion/tracking/core/PoseCsv.hpp"

#include <gtest/gtest.h>

#include <cstring>

#include "nasion/tracking/testing/JacobianCheck.hpp"

namespace nasion::core {
namespace {

TEST(PoseCsv, WriteThenReadRoundTrips) {
  std::string text = std::string(kPoseCsvHeader) + ",extra\n";
  std::vector<PoseRow> rows;
  for (int k = 0; k < 50; ++k) {
    PoseRow r;
    r.tUs = 1'000'000 + k * 33'333;
    r.seq = static_cast<std::uint64_t>(k);
    r.valid = k % 7 != 3;
    std::strcpy(r.status, r.valid ? "TRACKING" : "LOST");
    r.ref_T_head = test::randomSe3(800.0);
    char buf[256];
    const std::size_t n = formatPoseRow(r, buf, sizeof buf);
    ASSERT_GT(n, 0u);
    text.append(buf, n).append(",ignored\n");
    rows.push_back(r);
  }
  const auto back = parsePoseCsv(text, "poses.csv");
  ASSERT_TRUE(back.ok()) << back.error().message;
  ASSERT_EQ(back->size(), rows.size());
  for (std::size_t i = 0; i < rows.size(); ++i) {
    EXPECT_EQ((*back)[i].tUs, rows[i].tUs);
    EXPECT_EQ((*back)[i].seq, rows[i].seq);
    EXPECT_EQ((*back)[i].valid, rows[i].valid);
    EXPECT_STREQ((*back)[i].status, rows[i].status);
    EXPECT_TRUE(
        test::posesNear((*back)[i].ref_T_head, rows[i].ref_T_head, 1e-4, 1e-8));  // file precision
  }
  char tiny[8];
  EXPECT_EQ(formatPoseRow(rows[0], tiny, sizeof tiny), 0u);
}

TEST(PoseCsv, ErrorsNameTheLineAndColumn) {
  const std::string h = std::string(kPoseCsvHeader) + "\n";
  const std::pair<std::string, std::string> cases[] = {
      {"", "empty file"},
      {"t_us,seq\n", "header must start with"},
      {h + "1,2,1,TRACKING,0,0,700,1,0,0\n", ":2: expected at least 11 columns, found 10"},
      {h + "x,2,1,TRACKING,0,0,700,1,0,0,0\n", ":2: column 't_us': not an integer ('x')"},
      {h + "1,-2,1,TRACKING,0,0,700,1,0,0,0\n", "column 'seq'"},
      {h + "1,2,2,TRACKING,0,0,700,1,0,0,0\n", "column 'valid': must be 0 or 1"},
      {h + "1,2,1,tracking,0,0,700,1,0,0,0\n", "column 'status'"},
      {h + "1,2,1,TRACKING,0,nan,700,1,0,0,0\n", "column 'ty_mm': not a finite number"},
      {h + "1,2,1,TRACKING,0,0,700,0.5,0,0,0\n",
       "column 'qw': the quaternion qw,qx,qy,qz is not unit"},
      {h + "1,2,1,TRUTH,0,0,700,1,0,0,0\n\n3,4,1,TRUTH,0,0,700,1,0,0,z\n",
       "poses.csv:4: column 'qz'"},
  };
  for (const auto& [text, want] : cases) {
    const auto r = parsePoseCsv(text, "poses.csv");
    ASSERT_FALSE(r.ok()) << want;
    EXPECT_NE(r.error().message.find(want), std::string::npos) << r.error().message;
  }
  EXPECT_TRUE(parsePoseCsv(h, "empty-body.csv").ok());
  EXPECT_FALSE(loadPoseCsv("/nonexistent/truth.csv").ok());
}

}  // namespace
}  // namespace nasion::core
