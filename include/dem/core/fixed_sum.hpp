#pragma once
/// Exact, order-independent summation of doubles (ARCHITECTURE principle 9, issue 3 item 5).
///
/// Each term is converted to a 128-bit fixed-point integer with 2^-64 resolution (range
/// ±9.2e18), so that sums are associative and the result does not depend on how the terms are
/// split across ranks or in which order they are added. The conversion truncates each term to
/// 5.4e-20 in absolute terms, far below double resolution for the quantities summed here
/// (forces ~1e-6..1e3 N, stiffnesses ~1e2..1e9 N/m, stress-tensor terms, fabric terms).
#include <cmath>
#include <cstdint>

#include "dem/core/error.hpp"

namespace dem {

__extension__ typedef __int128 Int128;  ///< GCC/Clang 128-bit integer

class FixedSum {
 public:
  using Int = Int128;
  static constexpr int kFracBits = 64;

  FixedSum() = default;
  explicit FixedSum(double x) { add(x); }

  /// Add one term. Throws NumericalError when the term is not finite or too large.
  void add(double x) {
    if (!std::isfinite(x) || std::fabs(x) >= 9.0e18) {
      throw NumericalError("FixedSum: term " + std::to_string(x) + " is not finite or exceeds 9e18");
    }
    acc_ += to_fixed(x);
  }
  /// x in fixed point, truncated towards zero: exactly static_cast<Int>(std::ldexp(x, 64)) for
  /// |x| < 9.0e18, without the two library calls (ldexp, __fixdfti) that made exact sums a few % of
  /// a step (perf of dem_bench: compute_wall_contacts adds five terms per wall contact).
  /// Every step is exact: y = x 2^64 (a power-of-two scaling), h = trunc(y 2^-64), and
  /// r = y - h 2^64 (|r| < 2^64, representable: its bits are a subset of y's).
  static Int to_fixed(double x) {
    const double y = x * 0x1p64;
    const double h = std::trunc(y * 0x1p-64);
    const double r = y - h * 0x1p64;
    const Int hi = static_cast<Int>(static_cast<std::int64_t>(h)) * (static_cast<Int>(1) << 64);
    const Int lo = r >= 0.0 ? static_cast<Int>(static_cast<std::uint64_t>(r)) : -static_cast<Int>(static_cast<std::uint64_t>(-r));
    return hi + lo;
  }
  void add(const FixedSum& o) { acc_ += o.acc_; }
  FixedSum& operator+=(double x) { add(x); return *this; }
  FixedSum& operator+=(const FixedSum& o) { acc_ += o.acc_; return *this; }

  /// The sum rounded to double (deterministic: depends only on the exact integer sum).
  double value() const {
    // Split so that the conversion of each half is exact before the final rounding.
    const Int hi = acc_ >> 64;
    const std::uint64_t lo = static_cast<std::uint64_t>(acc_);
    return static_cast<double>(static_cast<std::int64_t>(hi)) +
           std::ldexp(static_cast<double>(lo), -kFracBits);
  }
  Int raw() const { return acc_; }
  static FixedSum from_raw(Int r) { FixedSum s; s.acc_ = r; return s; }
  bool operator==(const FixedSum& o) const { return acc_ == o.acc_; }

 private:
  Int acc_ = 0;
};

}  // namespace dem
