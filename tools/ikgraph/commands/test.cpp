// `ikgraph test SPEC...`: graph tests — bake a graph, check expectations on the result.
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <limits>
#include <nlohmann/json.hpp>
#include <optional>
#include <sstream>
#include <string>

#include "cli.h"
#include "graph_job.h"
#include "ikg/graph/baker.h"
#include "ikg/runtime/forward_kinematics.h"
#include "ikg/runtime/json_limits.h"
#include "ikg/runtime/sampling.h"
#include "quality_report.h"

namespace ikg::cli {
namespace {

namespace fs = std::filesystem;
using json = nlohmann::json;

struct TestOptions {
  std::vector<std::string> specs;
  bool update_snapshots = false;
};

struct Tally {
  int passed = 0;
  int failed = 0;
};

void report(Tally& tally, bool pass, const std::string& what) {
  (pass ? tally.passed : tally.failed) += 1;
  std::printf("%s %s\n", pass ? "PASS" : "FAIL", what.c_str());
}

// "${NAME}/x.glb" → the environment variable's value; relative paths are taken from the spec's
// folder, so a spec runs the same from any working directory.
Result<fs::path> resolve_path(const std::string& spec, const std::string& field,
                              const std::string& text) {
  std::string out;
  for (std::size_t i = 0; i < text.size(); ++i) {
    if (text.compare(i, 2, "${") == 0) {
      const std::size_t end = text.find('}', i);
      if (end == std::string::npos) return Error{spec + ": " + field + ": unclosed ${"};
      const std::string name = text.substr(i + 2, end - i - 2);
      const char* value = std::getenv(name.c_str());
      if (!value)
        return Error{spec + ": " + field + ": environment variable " + name + " is not set"};
      out += value;
      i = end;
    } else {
      out += text[i];
    }
  }
  fs::path p(out);
  if (p.is_relative()) p = fs::path(spec).parent_path() / p;
  return p;
}

// A JSON value as the user wrote it, cut short for messages.
std::string shown(const json& v) {
  return shortened(v.dump());
}

// A spec or a snapshot, parsed: "<file>: cannot read <what>" (a folder opens as a stream and
// throws on its first read), too deep, or not JSON.
Result<json> read_json_file(const fs::path& file, const std::string& what) {
  std::error_code ec;
  std::ifstream in(file, std::ios::binary);
  if (!in || !fs::is_regular_file(file, ec)) return Error{file.string() + ": cannot read " + what};
  std::ostringstream text;
  text << in.rdbuf();
  if (auto why = json_depth_problem(text.view())) return Error{file.string() + ": " + *why};
  json body = json::parse(text.view(), nullptr, false);
  if (body.is_discarded()) return Error{file.string() + ": not valid JSON"};
  return body;
}

// A spec's number that becomes a float: 1e39 is a finite double but would be an infinite float,
// which is not what was written.
Result<float> read_float(const json& v, const std::string& where) {
  if (!v.is_number()) return Error{where + ": expected a number, got " + shown(v)};
  const double d = v.get<double>();
  if (!(std::abs(d) <= static_cast<double>(std::numeric_limits<float>::max())))
    return Error{where + ": " + shown(v) + " is out of float range (magnitude at most 3.4e38)"};
  return static_cast<float>(d);
}

Result<Vec3> read_vec3(const json& v, const std::string& where) {
  if (!v.is_array() || v.size() != 3) return Error{where + ": expected [x, y, z], got " + shown(v)};
  Vec3 out;
  for (int i = 0; i < 3; ++i) {
    auto c = read_float(v[i], where + "[" + std::to_string(i) + "]");
    if (!c) return c.error();
    out[i] = *c;
  }
  return out;
}

// A tolerance or bound that is a distance: a number, not negative (a negative one failed every
// check, or silently turned max_step off). `fallback` when the key is absent.
Result<double> read_distance(const json& x, const char* key, double fallback,
                             const std::string& where) {
  if (!x.contains(key)) return fallback;
  const json& v = x[key];
  if (!v.is_number() || !(v.get<double>() >= 0.0))
    return Error{where + "." + key + ": " + shown(v) + " is not a distance (a number >= 0)"};
  return v.get<double>();
}

std::string fmt(double v) {
  char buffer[32];
  std::snprintf(buffer, sizeof buffer, "%.3g", v);
  return buffer;
}

// Largest difference between two transforms, the quaternions compared up to sign.
double difference(const Transform& a, const Transform& b) {
  const double q = std::min((a.rotation.coeffs() - b.rotation.coeffs()).cwiseAbs().maxCoeff(),
                            (a.rotation.coeffs() + b.rotation.coeffs()).cwiseAbs().maxCoeff());
  return std::max({double((a.translation - b.translation).cwiseAbs().maxCoeff()), q,
                   double((a.scale - b.scale).cwiseAbs().maxCoeff())});
}

json snapshot_json(const Skeleton& skeleton, const BakedClip& clip) {
  json frames = json::array();
  const int joints = skeleton.joint_count();
  for (std::size_t f = 0; f < clip.times.size(); ++f) {
    json pose = json::array();
    for (int j = 0; j < joints; ++j) {
      const Transform& t = clip.frames[f * joints + j];
      pose.push_back({t.translation.x(), t.translation.y(), t.translation.z(), t.rotation.x(),
                      t.rotation.y(), t.rotation.z(), t.rotation.w(), t.scale.x(), t.scale.y(),
                      t.scale.z()});
    }
    frames.push_back(std::move(pose));
  }
  return {{"ikgraph_snapshot", 1},
          {"joints", skeleton.names},
          {"times", clip.times},
          {"frames", std::move(frames)}};
}

// A snapshot file as snapshot_json() writes it, checked before any of it is read: a frame or a
// joint short of its ten numbers was read past its end.
Status check_snapshot(const json& stored, const std::string& file) {
  const auto bad = [&](const std::string& element, const std::string& why) -> Status {
    return Error{file + ": " + element + ": " + why + " (not a snapshot file?)"};
  };
  if (!stored.is_object() || !stored.contains("ikgraph_snapshot") ||
      stored["ikgraph_snapshot"] != 1)
    return bad("ikgraph_snapshot", "expected 1");
  if (!stored.contains("joints") || !stored["joints"].is_array() ||
      !std::all_of(stored["joints"].begin(), stored["joints"].end(),
                   [](const json& j) { return j.is_string(); }))
    return bad("joints", "expected an array of joint names");
  if (!stored.contains("frames") || !stored["frames"].is_array())
    return bad("frames", "expected an array of frames");
  const std::size_t joints = stored["joints"].size();
  const json& frames = stored["frames"];
  for (std::size_t f = 0; f < frames.size(); ++f) {
    const std::string at = "frames[" + std::to_string(f) + "]";
    if (!frames[f].is_array() || frames[f].size() != joints)
      return bad(at, "expected " + std::to_string(joints) + " joints");
    for (std::size_t j = 0; j < joints; ++j) {
      const json& t = frames[f][j];
      if (!t.is_array() || t.size() != 10 ||
          !std::all_of(t.begin(), t.end(), [](const json& v) { return v.is_number(); }))
        return bad(at + "[" + std::to_string(j) + "]",
                   "expected 10 numbers (translation, rotation, scale)");
    }
  }
  return Ok{};
}

// A scratch folder for the round trip, removed on every path out.
struct TempFolder {
  fs::path path;
  TempFolder() {
    static int counter = 0;
    path = fs::temp_directory_path() /
           ("ikgraph-test-" + std::to_string(::getpid()) + "-" + std::to_string(counter++));
    fs::create_directories(path);
  }
  ~TempFolder() {
    std::error_code ec;
    fs::remove_all(path, ec);
  }
};

struct Spec {
  std::string file;
  json body;
};

// The spec's "feet" for the metrics: "ANKLE[:TOE],..." or [{"bone": ANKLE, "toe": TOE}, ...];
// none: the graph's FootPlant node, else the legs guessed from the skeleton.
Result<std::vector<ReportFoot>> spec_feet(const std::string& name, const json& s,
                                          const Skeleton& skeleton) {
  if (!s.contains("feet")) return std::vector<ReportFoot>{};
  const json& f = s["feet"];
  std::string text;
  if (f.is_string()) {
    text = f.get<std::string>();
  } else if (f.is_array() && !f.empty()) {
    for (const json& r : f) {
      if (!r.is_object() || !r.contains("bone") || !r["bone"].is_string() ||
          (r.contains("toe") && !r["toe"].is_string()))
        return Error{name + ": feet: expected [{\"bone\": ankle, \"toe\": toe}, ...]"};
      text += (text.empty() ? "" : ",") + r["bone"].get<std::string>() +
              (r.contains("toe") ? ":" + r["toe"].get<std::string>() : "");
    }
  } else {
    return Error{name +
                 ": feet: expected \"ANKLE:TOE,...\" or [{\"bone\": ankle, \"toe\": toe}, ...]"};
  }
  return parse_feet(text, skeleton, name + ": feet");
}

// Runs one spec; returns false on bad input (already reported). `at` names the element being read,
// for the caller's message when a field has the wrong JSON type.
bool run_spec(const Spec& spec, const TestOptions& o, Tally& tally, std::string& at) {
  const std::string& name = spec.file;
  at = name;
  const json& s = spec.body;
  auto string_field = [&](const char* key) -> std::string {
    return s.contains(key) && s[key].is_string() ? s[key].get<std::string>() : std::string();
  };
  // Compared as JSON, not read as an int: 1e39 converted to int is undefined.
  if (!s.is_object() || !s.contains("ikgraph_test") || !s["ikgraph_test"].is_number() ||
      s["ikgraph_test"] != 1) {
    fail(Error{name + ": ikgraph_test: expected 1 (a graph test spec)"});
    return false;
  }
  for (const char* key : {"input", "graph"}) {
    if (string_field(key).empty()) {
      fail(Error{name + ": " + key + ": missing (a path)"});
      return false;
    }
  }
  if (!s.contains("expect") || !s["expect"].is_array() || s["expect"].empty()) {
    fail(Error{name + ": expect: missing (a non-empty array of expectations)"});
    return false;
  }
  auto input = resolve_path(name, "input", string_field("input"));
  if (!input) return fail(input.error()), false;
  auto graph = resolve_path(name, "graph", string_field("graph"));
  if (!graph) return fail(graph.error()), false;

  auto prepared = prepare_graph(*graph, *input, string_field("skin"));
  if (!prepared) return fail(prepared.error()), false;
  GraphJob& job = **prepared;
  if (job.clips.empty()) return fail(Error{input->string() + ": no clips"}), false;
  int clip_index = 0;
  if (!string_field("clip").empty()) {
    auto found = job.document.find_clip(string_field("clip"));
    if (!found) return fail(found.error()), false;
    clip_index = *found;
  }
  const Clip& clip = job.clips[clip_index];
  const Skeleton& skeleton = job.target_skeleton();
  BakeOptions options;
  if (s.contains("fps")) {
    // The range --fps takes: beyond it a rate is a typo, not a request for billions of frames
    // (or for two).
    const std::string where = name + ": fps";
    auto fps = read_float(s["fps"], where);
    if (!fps) return fail(fps.error()), false;
    if (Status ok = check_fps(where.c_str(), *fps); !ok) return fail(ok.error()), false;
    options.fps = *fps;
    job.fps = *fps;  // what nodes plan from the pose reaching them is baked at it too
  }
  if (Status fits = check_frame_budget(input->string(), clip,
                                       options.fps > 0.0f ? options.fps : key_rate(clip),
                                       skeleton.joint_count());
      !fits)
    return fail(fits.error()), false;
  auto graph_for_clip = job.compile_for(clip_index);
  if (!graph_for_clip) return fail(graph_for_clip.error()), false;
  BakeResult baked = bake(*graph_for_clip, clip, options);
  const int joints = skeleton.joint_count();
  const std::size_t frames = baked.clip.times.size();

  // Expectations are checked on the file as `bake` writes it: written, read back, resampled.
  baked.clip.name = clip.name + "_test";
  baked.clip.skeleton = job.skeleton;
  baked.clip.source_clip = &job.document.clips[clip_index];
  {
    TempFolder temp;
    const fs::path written = temp.path / "baked.glb";
    if (auto ok = write_gltf(job.document, std::span(&baked.clip, 1), written); !ok)
      return fail(ok.error()), false;
    auto reread = load_gltf(written);
    if (!reread) return fail(reread.error()), false;
    const Clip back = bind(reread->clips.back(), reread->skeletons[job.skeleton]);
    SamplingCache cache;
    cache.reset(back);
    for (std::size_t f = 0; f < frames; ++f)
      sample(back, skeleton, baked.clip.times[f], cache,
             std::span(baked.clip.frames).subspan(f * joints, joints));
  }

  // The motion-quality metrics, measured on the first metric expectation.
  std::optional<MeasuredBake> measured;
  for (std::size_t e = 0; e < s["expect"].size(); ++e) {
    const json& x = s["expect"][e];
    const std::string where = name + ": expect[" + std::to_string(e) + "]";
    at = where;
    if (!x.is_object()) return fail(Error{where + ": expected an object (an expectation)"}), false;
    auto tolerance_read = read_distance(x, "tolerance", 1e-5, where);
    if (!tolerance_read) return fail(tolerance_read.error()), false;
    const double tolerance = *tolerance_read;
    if (x.contains("bone")) {
      if (!x["bone"].is_string()) return fail(Error{where + ".bone: expected a bone name"}), false;
      const std::string bone = x["bone"].get<std::string>();
      const int joint = skeleton.find(bone);
      if (joint < 0)
        return fail(Error{where + ".bone: " + shown(json(bone)) + " not in the skeleton"}), false;
      // Which frames: "frame", "time", or "frames" ("all", [f, ...] or {"from": a, "to": b}).
      std::vector<std::size_t> picked;
      std::string frames_text;
      if (x.contains("frames")) {
        const json& sel = x["frames"];
        if (sel.is_string() && sel.get<std::string>() == "all") {
          for (std::size_t f = 0; f < frames; ++f) picked.push_back(f);
          frames_text = "every frame";
        } else if (sel.is_array() && !sel.empty()) {
          for (const json& f : sel) {
            if (!f.is_number_unsigned())
              return fail(Error{where + ".frames: " + shown(f) + " is not a frame number"}), false;
            picked.push_back(f.get<std::size_t>());
          }
          frames_text = std::to_string(picked.size()) + " frames";
        } else if (sel.is_object() && sel.contains("from") && sel.contains("to")) {
          for (const char* end : {"from", "to"})
            if (!sel[end].is_number_unsigned())
              return fail(Error{where + ".frames." + end + ": " + shown(sel[end]) +
                                " is not a frame number"}),
                     false;
          const std::size_t from = sel["from"].get<std::size_t>(),
                            to = sel["to"].get<std::size_t>();
          if (to < from) return fail(Error{where + ".frames: \"to\" before \"from\""}), false;
          // Checked before the range is listed: {"to": 1e12} must not list 1e12 frames first.
          if (to >= frames)
            return fail(Error{where + ".frames.to: " + std::to_string(to) +
                              " past the last frame " + std::to_string(frames - 1)}),
                   false;
          for (std::size_t f = from; f <= to; ++f) picked.push_back(f);
          frames_text = "frames " + std::to_string(from) + ".." + std::to_string(to);
        } else {
          return fail(Error{where +
                            ".frames: expected \"all\", [f, ...] or {\"from\": a, \"to\": b}"}),
                 false;
        }
      } else {
        std::size_t f = 0;
        if (x.contains("frame")) {
          if (!x["frame"].is_number_unsigned())
            return fail(Error{where + ".frame: " + shown(x["frame"]) + " is not a frame number"}),
                   false;
          f = x["frame"].get<std::size_t>();
        } else if (x.contains("time")) {
          if (!x["time"].is_number())
            return fail(Error{where + ".time: " + shown(x["time"]) + " is not a time in seconds"}),
                   false;
          const double t = x["time"].get<double>();
          // "The first frame at or after": none after the last frame, as with "frame".
          if (t > baked.clip.times[frames - 1] + 1e-6)
            return fail(Error{where + ".time: " + shown(x["time"]) +
                              " s is after the last frame (" + fmt(baked.clip.times[frames - 1]) +
                              " s)"}),
                   false;
          while (f + 1 < frames && baked.clip.times[f] + 1e-6 < t) ++f;
        }
        picked.push_back(f);
        frames_text = "frame " + std::to_string(f);
      }
      for (std::size_t f : picked)
        if (f >= frames)
          return fail(Error{where + ".frame: " + std::to_string(f) + " past the last frame " +
                            std::to_string(frames - 1)}),
                 false;
      // What the position is checked against: a fixed point, or where a bone of the SOURCE clip
      // is at the same frame plus a model-space offset.
      std::optional<Vec3> fixed;
      int follow_joint = -1;
      Vec3 follow_offset = Vec3::Zero();
      if (x.contains("position") && x.contains("follows"))
        return fail(Error{where + ": give position or follows, not both"}), false;
      if (x.contains("position")) {
        auto position = read_vec3(x["position"], where + ".position");
        if (!position) return fail(position.error()), false;
        fixed = *position;
      } else if (x.contains("follows")) {
        const json& fo = x["follows"];
        if (!fo.is_object() || !fo.contains("bone") || !fo["bone"].is_string())
          return fail(Error{where + ".follows: expected {\"bone\": name, \"offset\": [x, y, z]}"}),
                 false;
        follow_joint = skeleton.find(fo["bone"].get<std::string>());
        if (follow_joint < 0)
          return fail(Error{where + ".follows.bone: \"" + fo["bone"].get<std::string>() +
                            "\" not in the skeleton"}),
                 false;
        if (fo.contains("offset")) {
          auto offset = read_vec3(fo["offset"], where + ".follows.offset");
          if (!offset) return fail(offset.error()), false;
          follow_offset = *offset;
        }
      } else if (!x.contains("max_step") && !x.contains("max_step_from_source")) {
        return fail(Error{where + ": a bone expectation needs position, follows, max_step or "
                                  "max_step_from_source"}),
               false;
      }
      // Continuity over consecutive frames of the list (f, f + 1): max_step bounds how far the
      // bone moves; max_step_from_source bounds how much its offset from the same bone of the
      // source changes (a pop shows there even when the source itself moves fast).
      const bool step_from_source = x.contains("max_step_from_source");
      if (x.contains("max_step") && step_from_source)
        return fail(Error{where + ": give max_step or max_step_from_source, not both"}), false;
      auto max_step_read = step_from_source ? read_distance(x, "max_step_from_source", -1.0, where)
                                            : read_distance(x, "max_step", -1.0, where);
      if (!max_step_read) return fail(max_step_read.error()), false;
      const double max_step = *max_step_read;  // -1: no continuity check
      const bool checks_position = fixed.has_value() || follow_joint >= 0;

      std::vector<Mat4> model(joints), source_model(joints);
      std::vector<Transform> source(skeleton.rest);
      SamplingCache cache;
      cache.reset(clip);
      double worst = 0.0, worst_step = 0.0;
      std::size_t worst_frame = picked.front(), worst_step_frame = picked.front();
      bool ok = true;
      std::optional<Vec3> previous;
      std::size_t previous_frame = 0;
      for (std::size_t f : picked) {
        local_to_model(skeleton, std::span(baked.clip.frames).subspan(f * joints, joints), model);
        const Vec3 actual = model[joint].block<3, 1>(0, 3);
        if (!actual.allFinite()) {
          ok = false;
          worst = std::numeric_limits<double>::infinity();
          worst_frame = f;
          break;
        }
        if (follow_joint >= 0 || step_from_source) {
          sample(clip, skeleton, baked.clip.times[f], cache, source);
          local_to_model(skeleton, source, source_model);
        }
        if (checks_position) {
          const Vec3 expected =
              fixed ? *fixed : Vec3(source_model[follow_joint].block<3, 1>(0, 3) + follow_offset);
          // In double: a float norm overflows from 1.8e19 m, well inside float positions.
          const double error = (actual.cast<double>() - expected.cast<double>()).norm();
          if (error > worst) worst = error, worst_frame = f;
          ok = ok && error <= tolerance;
        }
        const Vec3 tracked =
            step_from_source ? Vec3(actual - source_model[joint].block<3, 1>(0, 3)) : actual;
        if (max_step >= 0.0 && previous && f == previous_frame + 1) {
          const double step = (tracked - *previous).norm();
          if (step > worst_step) worst_step = step, worst_step_frame = f;
          ok = ok && step <= max_step;
        }
        previous = tracked;
        previous_frame = f;
      }
      std::string what = where + " " + bone + " at " + frames_text;
      if (follow_joint >= 0)
        what += " follows source " + skeleton.names[follow_joint] + " + [" +
                fmt(follow_offset.x()) + ", " + fmt(follow_offset.y()) + ", " +
                fmt(follow_offset.z()) + "]";
      if (!std::isfinite(worst)) {
        what += ": not finite at frame " + std::to_string(worst_frame);
      } else {
        if (checks_position)
          what +=
              ": off by " + fmt(worst) + " m" +
              (picked.size() > 1 ? " at worst (frame " + std::to_string(worst_frame) + ")" : "") +
              " (tolerance " + fmt(tolerance) + ")";
        if (max_step >= 0.0)
          what += std::string(checks_position ? ";" : ":") +
                  (step_from_source ? " largest step of its offset from the source "
                                    : " largest step ") +
                  fmt(worst_step) + " m (frame " + std::to_string(worst_step_frame) + ", " +
                  (step_from_source ? "max_step_from_source " : "max_step ") + fmt(max_step) + ")";
      }
      report(tally, ok, what);
    } else if (x.contains("snapshot")) {
      if (!x["snapshot"].is_string())
        return fail(Error{where + ".snapshot: expected a path, got " + shown(x["snapshot"])}),
               false;
      auto path = resolve_path(name, where + ".snapshot", x["snapshot"].get<std::string>());
      if (!path) return fail(path.error()), false;
      const json now = snapshot_json(skeleton, baked.clip);
      if (o.update_snapshots) {
        // A snapshot path that names a file this test reads would replace it: the input is never
        // modified, whatever the spec says.
        std::vector<std::pair<fs::path, std::string>> read{
            {fs::path(name), "the spec"}, {*input, "the input"}, {*graph, "the graph"}};
        for (auto& [file, element] : files_read_by(job.graph_file))
          read.emplace_back(file, "a file the graph reads (" + element + ")");
        std::error_code same_ec;
        for (const auto& [file, what] : read)
          if (fs::equivalent(*path, file, same_ec))
            return fail(Error{where + ".snapshot: " + path->string() + " is " + what +
                              ", not a snapshot; not overwritten"}),
                   false;
        // Any other file it would replace must be a snapshot already: the path may name a
        // buffer of the input (SimpleSkin.gltf's skinAnimation.bin), or anything else.
        if (fs::exists(*path, same_ec)) {
          const auto old = read_json_file(*path, "the snapshot");
          if (!old || !old->is_object() || !old->contains("ikgraph_snapshot") ||
              (*old)["ikgraph_snapshot"] != 1)
            return fail(Error{where + ".snapshot: " + path->string() +
                              " exists and is not a snapshot file; not overwritten"}),
                   false;
        }
        if (Status written = write_file_atomically(*path, now.dump(1) + "\n", "the snapshot");
            !written)
          return fail(written.error()), false;
        report(tally, true, where + " snapshot " + path->string() + " rewritten");
        continue;
      }
      std::error_code ec;
      if (!fs::exists(*path, ec))
        return fail(Error{path->string() + ": missing snapshot (run with --update-snapshots)"}),
               false;
      auto read = read_json_file(*path, "the snapshot");
      if (!read) return fail(read.error()), false;
      json stored = std::move(*read);
      if (Status shape = check_snapshot(stored, path->string()); !shape)
        return fail(shape.error()), false;
      double worst = 0.0;
      bool shape_ok = stored["frames"].size() == frames && stored["joints"] == now["joints"];
      for (std::size_t f = 0; shape_ok && f < frames; ++f)
        for (int j = 0; j < joints; ++j)
          for (int k = 0; k < 10; ++k) {
            double d = std::abs(stored["frames"][f][j][k].get<double>() -
                                now["frames"][f][j][k].get<double>());
            if (k >= 3 && k < 7)  // quaternions up to sign
              d = std::min(d, std::abs(stored["frames"][f][j][k].get<double>() +
                                       now["frames"][f][j][k].get<double>()));
            worst = std::max(worst, d);
          }
      report(tally, shape_ok && worst <= tolerance,
             where + " snapshot " + path->filename().string() +
                 (shape_ok
                      ? ": largest difference " + fmt(worst) + " (tolerance " + fmt(tolerance) + ")"
                      : ": frames or joints differ"));
    } else if (x.contains("equals_source")) {
      if (x["equals_source"] != true)
        return fail(Error{where + ".equals_source: expected true"}), false;
      // The baked clip against the source sampled at the same frames: every joint's local TRS, or
      // only the joints in "bones", or all but those in "except" (the joints a graph leaves alone).
      std::vector<char> compared(joints, 1);
      std::string which = "";
      for (const char* key : {"bones", "except"}) {
        if (!x.contains(key)) continue;
        if (!x[key].is_array() || x[key].empty())
          return fail(Error{where + "." + key + ": expected a non-empty array of bone names"}),
                 false;
        if (x.contains("bones") && x.contains("except"))
          return fail(Error{where + ": give bones or except, not both"}), false;
        const bool only = std::string(key) == "bones";
        std::fill(compared.begin(), compared.end(), only ? 0 : 1);
        for (const json& b : x[key]) {
          const int j = b.is_string() ? skeleton.find(b.get<std::string>()) : -1;
          if (j < 0)
            return fail(Error{where + "." + key + ": " + shown(b) + " not in the skeleton"}), false;
          compared[j] = only ? 1 : 0;
        }
        which = only ? " (" + std::to_string(x[key].size()) + " bones)"
                     : " (all but " + std::to_string(x[key].size()) + " bones)";
      }
      std::vector<Transform> source(skeleton.rest);
      SamplingCache cache;
      cache.reset(clip);
      double worst = 0.0;
      std::string worst_joint;
      for (std::size_t f = 0; f < frames; ++f) {
        sample(clip, skeleton, baked.clip.times[f], cache, source);
        for (int j = 0; j < joints; ++j) {
          if (!compared[j]) continue;
          const double d = difference(source[j], baked.clip.frames[f * joints + j]);
          if (std::isnan(d) || d > worst) worst = d, worst_joint = skeleton.names[j];
        }
      }
      report(tally, worst <= tolerance,
             where + " equals the source" + which + ": largest difference " + fmt(worst) +
                 (worst_joint.empty() ? "" : " (" + worst_joint + ")") + " (tolerance " +
                 fmt(tolerance) + ")");
    } else if (x.contains("metric")) {
      if (!x["metric"].is_string())
        return fail(Error{where + ".metric: expected a metric name"}), false;
      if (!measured) {
        auto feet = spec_feet(name, s, skeleton);
        if (!feet) return fail(feet.error()), false;
        auto m = measure_bake(clip, **graph_for_clip, &job.graph_file, baked, std::move(*feet),
                              "the spec's feet");
        if (!m) return fail(Error{name + ": " + m.error().message}), false;
        measured = std::move(*m);
      }
      const std::string metric = x["metric"].get<std::string>();
      const std::optional<double> value = metric_value(measured->report.baked, metric);
      if (!value) {
        std::string names;
        for (const MetricInfo& m : metric_list())
          names += (names.empty() ? "" : ", ") + std::string(m.name);
        return fail(Error{where + ".metric: \"" + metric + "\" is not a metric (" + names + ")"}),
               false;
      }
      const double source = *metric_value(measured->report.source, metric);
      bool any = false;
      for (const char* bound : {"max", "min", "max_ratio_to_source", "reduction_at_least"}) {
        if (!x.contains(bound)) continue;
        if (!x[bound].is_number())
          return fail(Error{where + "." + bound + ": expected a number"}), false;
        any = true;
        const double limit = x[bound].get<double>();
        const std::string b = bound;
        std::string what =
            where + " " + metric + " " + fmt(*value) + " (source " + fmt(source) + ")";
        bool pass = false;
        if (b == "max" || b == "min") {
          pass = b == "max" ? *value <= limit : *value >= limit;
          what += "; " + b + " " + fmt(limit);
        } else if (b == "max_ratio_to_source") {
          // A zero source allows only zero: any other value is infinitely many times larger.
          const double ratio =
              source != 0.0 ? *value / source
                            : (*value == 0.0 ? 1.0 : std::numeric_limits<double>::infinity());
          pass = ratio <= limit;
          what += ": " + fmt(ratio) + " x the source; max_ratio_to_source " + fmt(limit);
        } else {
          // Nothing to reduce when the source is zero: a zero result passes.
          const double reduction =
              source != 0.0 ? 1.0 - *value / source
                            : (*value == 0.0 ? 1.0 : -std::numeric_limits<double>::infinity());
          pass = reduction >= limit;
          what += ": reduced by " + fmt(100.0 * reduction) + "%; reduction_at_least " +
                  fmt(100.0 * limit) + "%";
        }
        report(tally, pass && std::isfinite(*value), what);
      }
      if (!any)
        return fail(Error{where + ": a metric expectation needs max, min, max_ratio_to_source or "
                                  "reduction_at_least"}),
               false;
    } else {
      return fail(Error{where + ": unknown expectation (bone, snapshot, equals_source or metric; "
                                "see docs/graph-tests.md)"}),
             false;
    }
  }
  return true;
}

int run_test(const TestOptions& o) {
  Tally tally;
  bool bad_input = false;
  for (const std::string& file : o.specs) {
    std::string at = file;
    auto body = read_json_file(file, "the test spec");
    if (!body) {
      fail(body.error());
      bad_input = true;
      continue;
    }
    try {
      bad_input |= !run_spec(Spec{file, std::move(*body)}, o, tally, at);
    } catch (const json::exception& e) {
      // A field of the wrong JSON type: one line naming the spec and the element being read.
      fail(Error{at + ": a field of the wrong type (" + json_error_text(e.what()) + ")"});
      bad_input = true;
    }
  }
  std::printf("%d passed, %d failed\n", tally.passed, tally.failed);
  if (bad_input) return exit_bad_input;
  return tally.failed ? exit_failed : exit_ok;
}

}  // namespace

void add_test_command(CLI::App& app, Run& run) {
  auto o = std::make_shared<TestOptions>();
  CLI::App* cmd = app.add_subcommand("test", "Run graph tests: bake, then check expectations");
  cmd->add_option("specs", o->specs, "Test spec files (.json); see docs/graph-tests.md")
      ->required()
      ->check(non_empty_path());
  cmd->add_flag("--update-snapshots", o->update_snapshots, "Rewrite snapshot files from this run");
  cmd->callback([&run, o] { run = [o] { return run_test(*o); }; });
}

}  // namespace ikg::cli
