#pragma once
// The atlas tile size N, one parameter every stage shares (`--tile`, `tile` in `tuv run`).
#include "host/core/params.hpp"

namespace tuv {

inline Param& declareTile(ParamTable& table, int& tile) {
  // 2048: a 8192 x 12288 atlas, 1.6 GB as floats; beyond that no device here allocates it.
  return table.add("tile", tile, "atlas tile size N (the atlas is 4N x 6N texels)", Range::between(8, 2048));
}

}  // namespace tuv
