// Reliability (issue 16): outputs made with other flags are never taken for done ones.
#include <catch2/catch.hpp>

#include "tests/helpers.hpp"

using namespace tuv::test;

TEST_CASE("tuv texture and tuv render refuse a folder their frames were made into with other flags",
          "[reliability][bad-input]") {
  const fs::path dir = freshDir("reliability_stale");
  const fs::path seq = makeSynth(dir / "seq", 2, 64, 16);
  const std::string in = "--frames " + (seq / "frames").string() + " --iuv " + (seq / "iuv").string();

  // Atlases: --tile 32, then --tile 64 into the same folder.
  REQUIRE(runTuv("texture " + in + " --tile 32 --out " + (dir / "atlases").string()).exitCode == 0);
  const CommandResult tile = runTuv("texture " + in + " --tile 64 --out " + (dir / "atlases").string());
  INFO(tile.output);
  CHECK(tile.exitCode == 2);
  CHECK_THAT(tile.output, Catch::Contains("--tile") && Catch::Contains("give another --out"));
  CHECK(runTuv("texture " + in + " --tile 32 --out " + (dir / "atlases").string()).exitCode == 0);  // the same: fine

  // Frames rendered through one atlas, then another.
  REQUIRE(runTuv("texture " + in + " --tile 32 --frame 0 --out " + (dir / "a.png").string()).exitCode == 0);
  REQUIRE(runTuv("texture " + in + " --tile 32 --frame 1 --out " + (dir / "b.png").string()).exitCode == 0);
  const std::string render = "render --iuv " + (seq / "iuv").string() + " --out " + (dir / "render").string();
  REQUIRE(runTuv(render + " --texture " + (dir / "a.png").string()).exitCode == 0);
  const CommandResult other = runTuv(render + " --texture " + (dir / "b.png").string());
  INFO(other.output);
  CHECK(other.exitCode == 2);
  CHECK_THAT(other.output, Catch::Contains("--texture"));
  const CommandResult again = runTuv(render + " --texture " + (dir / "a.png").string());
  CHECK(again.exitCode == 0);
  CHECK_THAT(again.output, Catch::Contains("nothing to do"));
}
