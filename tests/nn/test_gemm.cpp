// The packed GEMM (host/nn/gemm.hpp) against a double-precision product over the same views:
// edges that fill neither a row group nor a column panel, transposed A, NCHW pixel views that
// run over several images, bias and accumulation.
#include <catch2/catch.hpp>

#include <random>

#include "host/core/errors.hpp"
#include "host/nn/gemm.hpp"
#include "tests/helpers.hpp"
#include "tests/nn/layer_checks.hpp"

namespace tuv::test {

namespace {
// C(i, j) = sum_k A(i, k) B(k, j) [+ bias] [+ C] in double, through the views' index(), and
// the sum of the terms' magnitudes: float rounding is relative to that, not to a result that
// cancels to near zero.
struct Product {
  std::vector<double> value, magnitude;
};
Product referenceProduct(int64_t rows, int64_t cols, int64_t depth, const std::vector<float>& a, const MatrixView& av,
                         const std::vector<float>& b, const MatrixView& bv, const std::vector<float>& c,
                         const MatrixView& cv, const std::vector<float>& bias, bool accumulate) {
  Product p{std::vector<double>(c.begin(), c.end()), std::vector<double>(c.size(), 0.0)};
  for (int64_t i = 0; i < rows; ++i)
    for (int64_t j = 0; j < cols; ++j) {
      double s = bias[i], m = std::abs(bias[i]);
      for (int64_t k = 0; k < depth; ++k) {
        const double term = double(a[av.index(i, k)]) * b[bv.index(k, j)];
        s += term;
        m += std::abs(term);
      }
      const int64_t at = cv.index(i, j);
      p.value[at] = accumulate ? p.value[at] + s : s;
      p.magnitude[at] = accumulate ? m + std::abs(c[at]) : m;
    }
  return p;
}

// The worst error over its value's magnitude, the sum of |terms| (the bound of float rounding).
double worstOverMagnitude(const std::vector<float>& got, const Product& want) {
  double worst = 0;
  for (size_t i = 0; i < got.size(); ++i) worst = std::max(worst, std::abs(got[i] - want.value[i]) / want.magnitude[i]);
  return worst;
}
}  // namespace

TEST_CASE("gemm: packed product equals the double reference over row-major, transposed and pixel views", "[nn]") {
  TensorPool pool(testDevice());
  PackedGemm gemm(pool);
  const int64_t rows = 13, depth = 37, images = 3, pixels = 50, cols = images * pixels;
  for (bool transposedA : {false, true})
    for (bool accumulate : {false, true}) {
      INFO("transposed A " << transposedA << ", accumulate " << accumulate);
      const std::vector<float> a = randomFloats(rows * depth, 1), b = randomFloats(depth * cols, 2),
                               bias = randomFloats(rows, 3), c0 = randomFloats(rows * cols, 4);
      Tensor ta(pool, {rows * depth}), tb(pool, {depth * cols}), tbias(pool, {rows}), tc(pool, {images, rows, pixels});
      ta.upload(a);
      tb.upload(b);
      tbias.upload(bias);
      tc.upload(c0);
      const MatrixView av =
          transposedA ? MatrixView::transposeOf(ta.buffer(), rows) : MatrixView::rowMajor(ta.buffer(), depth);
      const MatrixView bv = MatrixView::channelsByPixels(tb.buffer(), depth, pixels);
      const MatrixView cv = MatrixView::channelsByPixels(tc.buffer(), rows, pixels);
      Tensor pa(pool, {int64_t(gemm.packedRows(rows, depth))}), pb(pool, {int64_t(gemm.packedPanels(depth, cols))});
      gemm.packRows(av, rows, depth, pa);
      gemm.packPanels(bv, depth, cols, pb);
      gemm.multiply(rows, cols, depth, pa, pb, cv, &tbias, accumulate);
      const Product want = referenceProduct(rows, cols, depth, a, av, b, bv, c0, cv, bias, accumulate);
      const double worst = worstOverMagnitude(tc.download(), want);
      INFO("worst relative error " << worst);
      CHECK(worst <= 1e-6);  // float's 6e-8 times a few dozen roundings
    }
}

TEST_CASE("gemm: packed buffers too small are refused", "[nn][bad-input]") {
  TensorPool pool(testDevice());
  PackedGemm gemm(pool);
  Tensor a(pool, {64}), packed(pool, {8});
  CHECK_THROWS_AS(gemm.packRows(MatrixView::rowMajor(a.buffer(), 8), 8, 8, packed), Error);
}

}  // namespace tuv::test
