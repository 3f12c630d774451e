// The raw U, V's map to the target (host/networks/input_map.hpp): the least-squares fit recovers a
// known polynomial per part from pixels where raw and target agree on the part, leaves the parts
// it cannot fit as they are, applies to whole maps, and its JSON reads back exactly and refuses
// anything else naming the file.
#include <catch2/catch.hpp>

#include <functional>
#include <random>

#include "host/core/errors.hpp"
#include "host/io/iuv_io.hpp"
#include "host/networks/input_map.hpp"
#include "tests/helpers.hpp"

namespace tuv::test {

namespace {
// The known maps: part 1 and part 2 each their own cubic, inside [0, 1] on [0, 1]^2.
cv::Vec2f known(int part, cv::Vec2f in) {
  const double u = in[0], v = in[1];
  if (part == 1) return {float(0.1 + 0.5 * u + 0.2 * v * v + 0.1 * u * u * u), float(0.2 + 0.3 * v + 0.2 * u * v)};
  return {float(0.9 - 0.6 * u + 0.1 * u * v), float(0.05 + 0.4 * v + 0.3 * u * u * v + 0.2 * v * v * v)};
}

// Two frames of 40 x 30: parts 1 (left) and 2 (right) with random U, V, the target their known
// map; part 3 on 5 pixels (too few to fit); 20 pixels of part 2 whose target is part 5, with
// a U, V far from the map's (left out of the fit).
struct Pairs {
  std::vector<fs::path> raw, target;
};
Pairs knownPairs(const fs::path& dir) {
  Pairs files;
  std::mt19937 rng(7);
  std::uniform_real_distribution<float> unit(0, 1);
  for (int f = 0; f < 2; ++f) {
    UvMap raw(40, 30), target(40, 30);
    for (int y = 0; y < 30; ++y)
      for (int x = 0; x < 40; ++x) {
        const int part = y == 0 && x < 5 ? 3 : x < 20 ? 1 : 2;
        const cv::Vec2f uv{unit(rng), unit(rng)};
        raw.part.at<uint8_t>(y, x) = part;
        raw.uv.at<cv::Vec2f>(y, x) = uv;
        const bool other = part == 2 && y == 29 && x >= 20;
        target.part.at<uint8_t>(y, x) = other ? 5 : part;
        target.uv.at<cv::Vec2f>(y, x) = other ? cv::Vec2f(0, 1) : part == 3 ? cv::Vec2f(0.5f, 0.5f) : known(part, uv);
      }
    raw.part.at<uint8_t>(5, 5) = 0;  // background: no U, V
    raw.uv.at<cv::Vec2f>(5, 5) = {0, 0};
    files.raw.push_back(dir / ("raw" + std::to_string(f) + ".npy"));
    files.target.push_back(dir / ("target" + std::to_string(f) + ".npy"));
    writeIuvNpy(files.raw.back(), raw);
    writeIuvNpy(files.target.back(), target);
  }
  return files;
}
}  // namespace

TEST_CASE("input map: the fit recovers each part's polynomial and leaves what it cannot fit", "[nn]") {
  const Pairs files = knownPairs(freshDir("input_map_fit"));
  const UvInputMap map = UvInputMap::fit(files.raw, files.target, 3);
  REQUIRE(map.coefficients.size() == 24);
  CHECK(map.coefficients[0].size() == 20);  // 10 terms for u, 10 for v
  CHECK(map.coefficients[1].size() == 20);
  CHECK(map.coefficients[2].empty());  // part 3: 10 pixels, under 10 a coefficient
  CHECK(map.coefficients[4].empty());  // part 5 is only the target's
  // u = 0.1 + 0.5 u + 0.2 v^2 + 0.1 u^3: terms 1, v, v^2, v^3, u, uv, uv^2, u^2, u^2 v, u^3.
  const std::vector<double> u1{0.1, 0, 0.2, 0, 0.5, 0, 0, 0, 0, 0.1};
  for (int k = 0; k < 10; ++k) CHECK(map.coefficients[0][k] == Approx(u1[k]).margin(1e-5));
  std::mt19937 rng(8);
  std::uniform_real_distribution<float> unit(0, 1);
  for (int i = 0; i < 200; ++i) {
    const cv::Vec2f in{unit(rng), unit(rng)};
    for (int part : {1, 2}) {
      const cv::Vec2f want = known(part, in), got = map.at(part, in);
      CHECK(got[0] == Approx(want[0]).margin(1e-5));
      CHECK(got[1] == Approx(want[1]).margin(1e-5));
    }
    CHECK(map.at(3, in) == in);   // not fitted: as it is
    CHECK(map.at(24, in) == in);  // absent
  }
  // A whole map: each part's pixels through it, clamped, background untouched.
  const UvMap raw = readIuv(files.raw[0]), mapped = map.apply(raw);
  CHECK(cv::countNonZero(mapped.part != raw.part) == 0);
  CHECK(mapped.uv.at<cv::Vec2f>(5, 5) == cv::Vec2f(0, 0));
  CHECK(mapped.uv.at<cv::Vec2f>(3, 30) == map.at(2, raw.uv.at<cv::Vec2f>(3, 30)));
  UvInputMap far = map;
  far.coefficients[0].assign(20, 0);
  far.coefficients[0][0] = 3;  // u = 3, v = 0 everywhere on part 1
  CHECK(far.at(1, {0.5f, 0.5f}) == cv::Vec2f(1, 0));
  // Degree 0: no map, nothing read.
  const UvInputMap none = UvInputMap::fit({"absent.npy"}, {"absent.npy"}, 0);
  CHECK(none.identity());
  const UvMap same = none.apply(raw);
  CHECK(cv::norm(same.uv, raw.uv, cv::NORM_INF) == 0);
}

TEST_CASE("input map: its JSON reads back exactly, and anything else is refused naming the file", "[nn][bad-input]") {
  const Pairs files = knownPairs(freshDir("input_map_json"));
  const UvInputMap map = UvInputMap::fit(files.raw, files.target, 2);
  const UvInputMap back = UvInputMap::fromJson(nlohmann::json::parse(map.toJson().dump()), "m.json");
  CHECK(back.degree == 2);
  CHECK(back.coefficients == map.coefficients);

  const nlohmann::json good = map.toJson();
  std::vector<std::pair<nlohmann::json, std::string>> bad;
  auto with = [&](const std::function<void(nlohmann::json&)>& change, const std::string& why) {
    nlohmann::json j = good;
    change(j);
    bad.emplace_back(j, why);
  };
  with([](nlohmann::json& j) { j = 3; }, "an object");
  with([](nlohmann::json& j) { j.erase("degree"); }, "integer degree");
  with([](nlohmann::json& j) { j["degree"] = 9; }, "degree 9, not 0..5");
  with([](nlohmann::json& j) { j["degree"] = 3; }, "part 1: none or 20");  // 12 coefficients of degree 2
  with([](nlohmann::json& j) { j["coefficients"].erase(0); }, "24 lists");
  with([](nlohmann::json& j) { j.erase("coefficients"); }, "24 lists");
  with([](nlohmann::json& j) { j["coefficients"][1][3] = "x"; }, "part 2: a coefficient is not a finite number");
  with([](nlohmann::json& j) { j["coefficients"][1] = 0.5; }, "part 2: none or 12");
  for (const auto& [j, why] : bad) {
    INFO(j.dump().substr(0, 80));
    CHECK_THROWS_AS(UvInputMap::fromJson(j, "m.json"), InputError);
    CHECK_THROWS_WITH(UvInputMap::fromJson(j, "m.json"),
                      Catch::Contains("m.json") && Catch::Contains("input_map") && Catch::Contains(why));
  }
}

}  // namespace tuv::test
