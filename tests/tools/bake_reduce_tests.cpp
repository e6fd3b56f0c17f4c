// `ikgraph bake --reduce`: the reduced file against the full bake, the key counts it reports, and
// one-line errors for bad tolerances.
#include <catch2/catch.hpp>
#include <nlohmann/json.hpp>

#include "ikg/runtime/runtime.h"
#include "support/test_support.h"

namespace fs = std::filesystem;
using ikg::test::run_ikgraph;

namespace {

std::string quoted(const fs::path& p) {
  return "'" + p.string() + "'";
}

const std::string legs_graph =
    std::string(IKG_SOURCE_DIR) + "/samples/graphs/walker_legs_fixed.json";

ikg::test::CommandResult bake(const fs::path& output, const std::string& extra) {
  return run_ikgraph("bake " + quoted(fs::path(legs_graph)) + " --input " +
                     quoted(ikg::test::sample_character()) + " --output " + quoted(output) + " " +
                     extra);
}

// Model-space joint positions of the file's clip `name`, at the times of the clip `timing` (the
// full bake's frame times), frame-major.
std::vector<ikg::Vec3> positions(const ikg::GltfDocument& doc, const std::string& name,
                                 const std::vector<float>& times) {
  const ikg::Skeleton& s = doc.skeletons[0];
  const ikg::Clip clip = ikg::bind(doc.clips[doc.find_clip(name).value()], s);
  ikg::SamplingCache cache;
  std::vector<ikg::Transform> pose(s.rest.size());
  std::vector<ikg::Mat4> model(s.rest.size());
  std::vector<ikg::Vec3> out;
  for (float t : times) {
    ikg::sample(clip, s, t, cache, pose);
    ikg::local_to_model(s, pose, model);
    for (const auto& m : model) out.push_back(m.block<3, 1>(0, 3));
  }
  return out;
}

}  // namespace

TEST_CASE("bake --reduce keeps every joint within TOL and the feet within the contact tolerance",
          "[tools][cli][bake][reduce]") {
  ikg::test::TempDir dir;
  REQUIRE(bake(dir / "full.glb", "").exit_code == 0);
  const auto r = bake(dir / "reduced.glb", "--reduce 0.002 --report " + quoted(dir / "r.json"));
  INFO(r.err);
  REQUIRE(r.exit_code == 0);
  const auto report = nlohmann::json::parse(ikg::test::read_file(dir / "r.json"));
  const auto& clip = report["clips"][0];
  const std::size_t before = clip["keys"]["before"], after = clip["keys"]["after"];
  CHECK(after < before);
  CHECK(r.out.find("keys " + std::to_string(before) + " -> " + std::to_string(after)) !=
        std::string::npos);
  CHECK(clip["reduction"]["joint_tolerance"].get<double>() == Approx(0.002));
  CHECK(clip["reduction"]["contact_tolerance"].get<double>() == Approx(0.0002));  // TOL / 10
  CHECK(clip["reduction"]["contacts"].get<int>() >= 2);

  auto full = ikg::load_gltf(dir / "full.glb");
  auto reduced = ikg::load_gltf(dir / "reduced.glb");
  REQUIRE(full.ok());
  REQUIRE(reduced.ok());
  const std::string name = clip["baked"];
  const ikg::Clip& full_clip = full->clips[full->find_clip(name).value()];
  REQUIRE(full_clip.timelines.size() == 1);
  const std::vector<float>& times = full_clip.timelines[0];
  // The written key counts are the reported ones.
  const ikg::Clip& reduced_clip = reduced->clips[reduced->find_clip(name).value()];
  std::size_t keys = 0;
  for (const auto& t : reduced_clip.tracks) keys += reduced_clip.timelines[t.timeline].size();
  CHECK(keys == after);
  CHECK(full_clip.tracks.size() * times.size() == before);

  const auto expected = positions(*full, name, times);
  const auto actual = positions(*reduced, name, times);
  REQUIRE(expected.size() == actual.size());
  float joint_error = 0.0f;
  for (std::size_t i = 0; i < expected.size(); ++i)
    joint_error = std::max(joint_error, (expected[i] - actual[i]).norm());
  CHECK(joint_error <= 0.002f);
  CHECK(joint_error > 0.0002f);  // it did reduce up to the tolerance

  // The feet (ankles and toes) during their contacts.
  const ikg::Skeleton& s = full->skeletons[0];
  const std::size_t joints = s.rest.size();
  float contact_error = 0.0f;
  REQUIRE(clip["reduction"]["held"].size() >= 2);
  for (const auto& c : clip["reduction"]["held"]) {
    const int ankle = s.find(c["joint"].get<std::string>());
    REQUIRE(ankle >= 0);
    const int first = c["first"], last = c["last"], n = static_cast<int>(times.size());
    for (int f = first; f != (last + 1) % n; f = (f + 1) % n)
      contact_error = std::max(contact_error,
                               (expected[f * joints + ankle] - actual[f * joints + ankle]).norm());
  }
  CHECK(contact_error <= 0.0002f);
}

TEST_CASE("bake --reduce is deterministic and TOL 0 is lossless", "[tools][cli][bake][reduce]") {
  ikg::test::TempDir dir;
  REQUIRE(bake(dir / "a.glb", "--reduce 0.001 --reduce-contacts 0.00005").exit_code == 0);
  REQUIRE(bake(dir / "b.glb", "--reduce 0.001 --reduce-contacts 0.00005").exit_code == 0);
  CHECK(ikg::test::read_file(dir / "a.glb") == ikg::test::read_file(dir / "b.glb"));

  REQUIRE(bake(dir / "full.glb", "").exit_code == 0);
  const auto zero = bake(dir / "zero.glb", "--reduce 0 --report " + quoted(dir / "z.json"));
  REQUIRE(zero.exit_code == 0);
  const auto report = nlohmann::json::parse(ikg::test::read_file(dir / "z.json"));
  CHECK(report["clips"][0]["keys"]["after"] <= report["clips"][0]["keys"]["before"]);
  auto full = ikg::load_gltf(dir / "full.glb");
  auto lossless = ikg::load_gltf(dir / "zero.glb");
  REQUIRE(full.ok());
  REQUIRE(lossless.ok());
  const std::string name = report["clips"][0]["baked"];
  const auto& times = full->clips[full->find_clip(name).value()].timelines[0];
  const auto expected = positions(*full, name, times);
  const auto actual = positions(*lossless, name, times);
  for (std::size_t i = 0; i < expected.size(); ++i)
    CHECK((expected[i] - actual[i]).norm() <= 1e-5f);
}

TEST_CASE("bake --reduce: a bad tolerance is one line, exit 2, nothing written",
          "[tools][cli][bake][reduce]") {
  ikg::test::TempDir dir;
  for (const std::string args :
       {"--reduce -1", "--reduce nan", "--reduce inf", "--reduce 1mm",
        "--reduce=", "--reduce 0.001 --reduce-contacts -0.5", "--reduce-contacts 0.001"}) {
    INFO(args);
    const auto r = bake(dir / "never.glb", args);
    CHECK(r.exit_code == 2);
    CHECK(std::count(r.err.begin(), r.err.end(), '\n') == 1);
    CHECK(r.err.find("--reduce") != std::string::npos);
    CHECK_FALSE(fs::exists(dir / "never.glb"));
  }
}
