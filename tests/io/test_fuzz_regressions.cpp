// Inputs the reader fuzzers (tests/fuzz) crashed on, kept in tests/data/fuzz/<reader>/: each
// must now be refused with an InputError naming the file and the problem, or read correctly.
#include <catch2/catch.hpp>

#include "host/core/errors.hpp"
#include "host/io/iuv_io.hpp"
#include "host/pipeline/run_config.hpp"
#include "host/texture/texture.hpp"

using namespace tuv;

namespace {
fs::path fuzzInput(const std::string& name) { return fs::path(TUV_SOURCE_DIR) / "tests/data/fuzz" / name; }

template <class Error, class Read>
void expectError(const fs::path& file, const std::string& problem, Read&& read) {
  try {
    read(file);
    FAIL("no error for " << file);
  } catch (const Error& e) {
    CHECK_THAT(e.what(), Catch::Contains(file.string()) && Catch::Contains(problem));
  }
}
}  // namespace

TEST_CASE("fuzz: a .npy shape of 20 digits is refused, not a std::out_of_range", "[io][fuzz]") {
  expectError<InputError>(fuzzInput("npy/shape_of_20_digits.npy"), "expected shape (H, W, 3)", readIuvNpy);
}

TEST_CASE("fuzz: a .npy whose header leaves the data unaligned reads its values", "[io][fuzz]") {
  // A crash only under UBSan (tests/fuzz builds); here the values show the copy is right.
  const UvMap uv = readIuvNpy(fuzzInput("npy/odd_header_length.npy"));
  REQUIRE(uv.size() == cv::Size(1, 1));
  CHECK(uv.part.at<uint8_t>(0, 0) == 1);
  CHECK(uv.uv.at<cv::Vec2f>(0, 0) == cv::Vec2f(0.5f, 0.5f));
}

TEST_CASE("fuzz: a 69-byte PNG claiming 30000x30000 pixels is refused before its allocation", "[io][fuzz]") {
  expectError<InputError>(fuzzInput("iuv_png/claims_30000x30000.png"), "claims 30000x30000 pixels", readIuvPng);
}

TEST_CASE("fuzz: an atlas with a DICOM signature is refused, not an abort in OpenCV's GDCM decoder", "[io][fuzz]") {
  // Found by fuzz_atlas from the seeds: "DICM" at byte 128 sent the bytes to GDCM, whose
  // assertion on the truncated file ended the process.
  expectError<InputError>(fuzzInput("atlas/dicom_signature_at_128.png"), "not a PNG, JPEG, BMP or TIFF file",
                          readTexture);
}

TEST_CASE("fuzz: a run config with a number beyond double (1e999) is refused as JSON", "[params][fuzz]") {
  RunConfig config;
  expectError<UsageError>(fuzzInput("run_config/number_overflow.json"), "not valid JSON (",
                          [&](const fs::path& file) { loadRunConfig(file, config); });
}

TEST_CASE("fuzz: a run config path with a 300-byte name is no such file, not a filesystem_error", "[params][fuzz]") {
  RunConfig config;
  loadRunConfig(fuzzInput("run_config/name_too_long.json"), config);
  try {
    config.validate();
    FAIL("no error for report.retexture " << config.retexture);
  } catch (const UsageError& e) {
    CHECK_THAT(e.what(), Catch::Contains("report.retexture: " + config.retexture.string() + ": no such file"));
  }
}
