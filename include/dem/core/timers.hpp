#pragma once
/// Wall-clock timers per named stage of the step (benchmark output: neighbour, contacts,
/// walls, integrate, ghosts, migration, stats, I/O). Timing never influences the physics.
#include <array>
#include <chrono>
#include <string_view>

namespace dem {

enum class Stage : int { Neighbor, Contacts, Walls, Integrate, Ghosts, Migration, Comm, Stats, IO, Other, kCount };
inline constexpr std::array<std::string_view, static_cast<int>(Stage::kCount)> kStageNames = {
    "neighbor", "contacts", "walls", "integrate", "ghosts", "migration", "comm", "stats", "io", "other"};

class StageTimers {
 public:
  using Clock = std::chrono::steady_clock;
  void add(Stage s, double seconds) { t_[static_cast<int>(s)] += seconds; }
  double get(Stage s) const { return t_[static_cast<int>(s)]; }
  double total() const { double a = 0; for (double x : t_) a += x; return a; }
  void reset() { t_.fill(0.0); }

  /// RAII scope: adds the elapsed time to a stage on destruction.
  class Scope {
   public:
    Scope(StageTimers& t, Stage s) : t_(t), s_(s), start_(Clock::now()) {}
    ~Scope() { t_.add(s_, std::chrono::duration<double>(Clock::now() - start_).count()); }
    Scope(const Scope&) = delete;
    Scope& operator=(const Scope&) = delete;
   private:
    StageTimers& t_;
    Stage s_;
    Clock::time_point start_;
  };

 private:
  std::array<double, static_cast<int>(Stage::kCount)> t_{};
};

}  // namespace dem
