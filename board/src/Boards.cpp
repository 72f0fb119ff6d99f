#include <array>

#include "generic-x86-64/Board.hpp"
#include "jetson-orin-nano/Board.hpp"
#include "loopback/Board.hpp"
#include "raspberry-pi-5/Board.hpp"

namespace nasion::board {

namespace {
constexpr std::array<const BoardSpec*, 4> kBoards = {&kGenericX86_64, &kRaspberryPi5,
                                                     &kJetsonOrinNano, &kLoopback};
}

const BoardSpec* findBoard(std::string_view name) noexcept {
  for (const BoardSpec* b : kBoards) {
    if (b->name == name) return b;
  }
  return nullptr;
}

std::size_t boardCount() noexcept {
  return kBoards.size();
}
const BoardSpec& boardAt(std::size_t i) noexcept {
  return *kBoards[i];
}

}  // namespace nasion::board
