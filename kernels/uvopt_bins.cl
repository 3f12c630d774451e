// UV optimization, part 1 of a step (included by uvopt.cl, never built alone): the pixels
// sorted into bins of BIN x BIN texels by the texels of their bilinear footprint, a counting
// sort (uvopt_bin_count, uvopt_bin_scan, uvopt_bin_scatter), and the bins' geometry. Needs
// warp.cl and the host's -DBIN -DBIN_RUN (host/optimize/optimizer.cpp).

// Bilinear footprint at texel position p: the top-left texel (in-tile), fractions.
inline int2 footprintAt(float2 p, int tile, float2* f) {
  const float last = (float)(tile - 1);
  const float2 q = (float2)(fmin(fmax(p.x, 0.0f), last), fmin(fmax(p.y, 0.0f), last));
  return bilinearCorner(q, tile, f);
}

// Bins are numbered part by part (part k's tile first), row by row inside a tile.
inline int binOf(int k, int2 corner, int binsPerSide) {
  return ((k - 1) * binsPerSide + corner.y / BIN) * binsPerSide + corner.x / BIN;
}

// A pixel's footprint covers 2 x 2 texels, and may straddle bins: it is a member of the bin of
// each of its four texels (m = 0: top-left; 1, 2, 3: right, below, below right, where that is
// another bin), so that each bin visits its own members alone.
inline int4 membershipBins(int k, float2 p, int tile, int binsPerSide) {
  float2 f;
  const int2 c = footprintAt(p, tile, &f);
  const int b = binOf(k, c, binsPerSide);
  const bool right = (c.x + 1) % BIN == 0, down = (c.y + 1) % BIN == 0;
  return (int4)(b, right ? b + 1 : -1, down ? b + binsPerSide : -1, right && down ? b + binsPerSide + 1 : -1);
}

// The counting sort's first pass: each pixel's bins and its places in them (memberBin and
// memberSlot hold four entries a pixel, -1 where a membership is absent; storing the bins is
// cheaper than finding them again in the scatter). A work-item takes BIN_RUN consecutive pixels
// and reserves the places of each stretch of them that share a bin (neighbouring pixels mostly
// do) with one atomic.

inline void reservePlaces(volatile global uint* binCount, global const int* memberBin, global uint* memberSlot, int m,
                          int bin, int from, int to) {
  if (bin < 0) return;
  uint n = 0;
  for (int i = from; i < to; ++i) n += memberBin[4 * i + m] == bin;
  uint place = atomic_add(binCount + bin, n);
  for (int i = from; i < to; ++i)
    if (memberBin[4 * i + m] == bin) memberSlot[4 * i + m] = place++;
}

kernel void uvopt_bin_count(global const uchar* part, global const float2* pos, int pixels, int tile, int binsPerSide,
                            volatile global uint* binCount, global int* memberBin, global uint* memberSlot) {
  const int i0 = get_global_id(0) * BIN_RUN, i1 = min(i0 + BIN_RUN, pixels);
  int stretchBin[4] = {-1, -1, -1, -1}, from[4] = {i0, i0, i0, i0};
  for (int i = i0; i < i1; ++i) {
    const int k = part[i];
    const int4 b = k != 0 ? membershipBins(k, pos[i], tile, binsPerSide) : (int4)(-1);
    vstore4(b, i, memberBin);
    const int bins[4] = {b.x, b.y, b.z, b.w};
    for (int m = 0; m < 4; ++m)
      if (bins[m] >= 0 && bins[m] != stretchBin[m]) {
        reservePlaces(binCount, memberBin, memberSlot, m, stretchBin[m], from[m], i);
        stretchBin[m] = bins[m];
        from[m] = i;
      }
  }
  for (int m = 0; m < 4; ++m) reservePlaces(binCount, memberBin, memberSlot, m, stretchBin[m], from[m], i1);
}

// binStart[b] = the first place of bin b in binPixels (binStart[bins] = all); the counts are
// zeroed for the next step. One work-item: a few thousand bins.
kernel void uvopt_bin_scan(global uint* binCount, int bins, global uint* binStart) {
  if (get_global_id(0) != 0) return;
  uint sum = 0;
  for (int b = 0; b < bins; ++b) {
    binStart[b] = sum;
    sum += binCount[b];
    binCount[b] = 0;
  }
  binStart[bins] = sum;
}

kernel void uvopt_bin_scatter(global const int* memberBin, global const uint* memberSlot, global const uint* binStart,
                              int pixels, global int* binPixels) {
  const int i = get_global_id(0);
  if (i >= pixels) return;
  const int4 b = vload4(i, memberBin);
  const uint4 s = vload4(i, memberSlot);
  if (b.x >= 0) binPixels[binStart[b.x] + s.x] = i;
  if (b.y >= 0) binPixels[binStart[b.y] + s.y] = i;
  if (b.z >= 0) binPixels[binStart[b.z] + s.z] = i;
  if (b.w >= 0) binPixels[binStart[b.w] + s.w] = i;
}

// A bin's texels: BIN x BIN of one tile, less at the tile's right and bottom edges.
typedef struct {
  int part;
  int2 origin;  // top-left texel of the bin in the tile
  int2 size;
} Bin;

inline Bin binAt(int b, int binsPerSide, int tile) {
  const int perTile = binsPerSide * binsPerSide, inTile = b % perTile;
  Bin r;
  r.part = b / perTile + 1;
  r.origin = (int2)(inTile % binsPerSide, inTile / binsPerSide) * BIN;
  r.size = (int2)(min(BIN, tile - r.origin.x), min(BIN, tile - r.origin.y));
  return r;
}
