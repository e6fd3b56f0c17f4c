// `ikgraph bake --report` on the bundled walker, a loop with root motion (issue 6): the report
// says it loops, as FootPlant plans it, and measures its seam across one loop's travel.
#include <catch2/catch.hpp>
#include <nlohmann/json.hpp>
#include <string>

#include "support/test_support.h"

namespace fs = std::filesystem;

TEST_CASE("bake --report: the walker's root-motion loop loops and its seam contact is one",
          "[tools][cli][bake][quality]") {
  ikg::test::TempDir dir;
  const auto quoted = [](const fs::path& p) { return "'" + p.string() + "'"; };
  const fs::path graph = fs::path(IKG_SOURCE_DIR) / "samples/graphs/walker_foot_plant.json";
  const auto r = ikg::test::run_ikgraph(
      "bake " + quoted(graph) + " --input " + quoted(ikg::test::sample_character()) + " --output " +
      quoted(dir / "planted.glb") + " --report " + quoted(dir / "report.json"));
  INFO(r.err);
  REQUIRE(r.exit_code == 0);
  const auto report = nlohmann::json::parse(ikg::test::read_file(dir / "report.json"));
  const auto& q = report["clips"][0]["quality"];
  CHECK(q["looping"] == true);

  // Two feet, one contact each per cycle: the right foot's runs over the seam (last < first) and
  // is measured as one, so neither the source's nor the baked clip's seam counts as a lift.
  int wrapping = 0;
  for (const auto& c : q["contacts"]) {
    const int first = c["first"], last = c["last"];
    if (last < first) {
      ++wrapping;
      CHECK(c["foot"] == "foot_r");
      CHECK(c["baked_skate"].get<double>() <= 1e-3);
    }
  }
  CHECK(q["contacts"].size() == 2);
  CHECK(wrapping == 1);
}
