#pragma once
/// Morton (Z-order) ordering of points. Global ids are assigned along this curve at generation,
/// so that id order is also a spatial order: the kernel walks pairs in id order (for rank-count
/// invariant sums) and stays cache-friendly.
#include <cstdint>
#include <vector>

#include "dem/core/types.hpp"

namespace dem {

/// Permutation that sorts the points along a 3-D Morton curve over their bounding box
/// (21 bits per axis; ties keep the input order).
std::vector<std::int32_t> morton_order(const std::vector<Vec3>& x);

}  // namespace dem
