// host/pipeline/training_log.hpp: loss.csv kept by column name across a resume.
#include <catch2/catch.hpp>

#include "host/core/files.hpp"
#include "host/networks/trainer.hpp"
#include "host/pipeline/training_log.hpp"
#include "tests/helpers.hpp"

using namespace tuv;

TEST_CASE("loss.csv from an older tuv keeps its rows by column name, nan in a column added since") {
  const fs::path dir = test::freshDir("training_log");
  const std::vector<std::string>& columns = lossColumns();
  REQUIRE(columns.size() >= 3);
  // An older file: the first two of today's loss columns, in the other order, and one retired column.
  const std::string a = columns[0], b = columns[1];
  writeFileAtomic(dir / "loss.csv", "step,phase," + b + ",retired," + a +
                                        "\n10,1,0.5,9,0.25\n"
                                        "20,1,0.75,9\n"  // damaged: a field short
                                        "20,1,0.125,9,1.5\n"
                                        "15,1,1,9,1\n"  // out of order
                                        "30,2,2,9,3\n"  // past the checkpoint
  );
  CHECK(startLossCsv(dir / "loss.csv", 20) == 2);
  std::string header = "step,phase";
  for (const std::string& c : columns) header += "," + c;
  auto row = [&](const std::string& step, const std::string& va, const std::string& vb) {
    std::string r = step + ",1," + va + "," + vb;
    for (size_t c = 2; c < columns.size(); ++c) r += ",nan";
    return r + "\n";
  };
  CHECK(readFile(dir / "loss.csv") == header + "\n" + row("10", "0.25", "0.5") + row("20", "1.5", "0.125"));

  // Today's file is kept as it is, up to the step.
  const std::string today = readFile(dir / "loss.csv");
  CHECK(startLossCsv(dir / "loss.csv", 20) == 2);
  CHECK(readFile(dir / "loss.csv") == today);
  CHECK(startLossCsv(dir / "loss.csv", 10) == 1);
  CHECK(readFile(dir / "loss.csv") == header + "\n" + row("10", "0.25", "0.5"));
  // And read back by readLossCsv, nan where a value was missing.
  const auto rows = readLossCsv(dir / "loss.csv");
  REQUIRE(rows.size() == 1);
  CHECK(rows[0].first == 10);
  CHECK(rows[0].second[0] == 0.25);
  CHECK(std::isnan(rows[0].second[2]));
  // No file: a header alone.
  CHECK(startLossCsv(dir / "none.csv", 5) == 0);
  CHECK(readFile(dir / "none.csv") == header + "\n");
}
