#include "bake_inputs.h"

#include <algorithm>
#include <atomic>
#include <cctype>
#include <cstdio>
#include <filesystem>
#include <limits>
#include <map>
#include <memory>
#include <mutex>
#include <nlohmann/json.hpp>
#include <optional>

#include "cli.h"
#include "graph_job.h"
#include "html_report.h"
#include "ikg/graph/bake_clips.h"
#include "ikg/graph/baker.h"
#include "ikg/runtime/batch_heap.h"
#include "ikg/runtime/exr.h"
#include "ikg/runtime/gltf.h"
#include "ikg/runtime/work_queue.h"
#include "progress.h"
#include "quality_report.h"
#include "reduce.h"

namespace ikg::cli {
namespace {

namespace fs = std::filesystem;

nlohmann::ordered_json node_report(const CompiledGraph& graph, const BakeResult& baked) {
  nlohmann::ordered_json nodes = nlohmann::ordered_json::array();
  for (std::size_t n = 0; n < graph.nodes().size(); ++n) {
    const CompiledNode& node = graph.nodes()[n];
    const NodeDiagnostics& d = baked.nodes[n];
    nlohmann::ordered_json reasons = nlohmann::ordered_json::object();
    for (const auto& r : d.reasons)
      if (r.text) reasons[r.text] = r.frames;
    if (d.other_reason_frames) reasons["other"] = d.other_reason_frames;
    // Per frame, the node's scalar outputs: a solver's reached / distance / iterations / error.
    nlohmann::ordered_json frames = nlohmann::ordered_json::object();
    for (const OutputTrace& trace : baked.traces) {
      if (trace.node != static_cast<int>(n)) continue;
      auto& values = frames[node.descriptor().outputs[trace.output].name];
      if (trace.width == 1) {
        values = trace.values;
        continue;
      }
      values = nlohmann::ordered_json::array();  // Vec3 outputs: [x, y, z] per frame
      for (std::size_t i = 0; i < trace.values.size(); i += trace.width)
        values.push_back(
            std::vector<float>(trace.values.begin() + i, trace.values.begin() + i + trace.width));
    }
    nodes.push_back({{"id", node.id},
                     {"type", node.descriptor().type},
                     {"live", node.live()},
                     {"frames_evaluated", d.frames_evaluated},
                     {"frames_passed_through", d.frames_passed_through},
                     {"pass_through_reasons", reasons},
                     {"milliseconds", d.nanoseconds * 1e-6},
                     {"per_frame", frames}});
  }
  return nodes;
}

// The animation texture path of each baked clip: `exr` itself for one clip; with --all-clips,
// one file per clip, the source clip's name appended to the stem ("crowd.exr" -> "crowd_Walk.exr";
// characters other than letters, digits, '-' and '_' become '_').
Result<std::vector<fs::path>> exr_paths(const std::string& exr, bool all_clips,
                                        const std::vector<std::string>& clip_names) {
  const fs::path base(exr);
  if (!all_clips) return std::vector<fs::path>{base};
  std::vector<fs::path> paths;
  for (const std::string& name : clip_names) {
    std::string safe = name;
    for (char& c : safe)
      if (!(std::isalnum(static_cast<unsigned char>(c)) || c == '-' || c == '_')) c = '_';
    fs::path p =
        base.parent_path() / (base.stem().string() + "_" + safe + base.extension().string());
    for (const auto& q : paths)
      if (q == p)
        return Error{exr + ": clips \"" + name + "\" and another both map to " + p.string() +
                     "; bake them one at a time with --clip"};
    paths.push_back(std::move(p));
  }
  return paths;
}

// One clip of an input, from its bake to the lines and report entry it gives.
struct ClipBake {
  int index = 0;  // in the input's clips
  BakedTask baked;
  std::optional<EncodedClip> encoded;  // its glTF animation
  std::optional<MeasuredBake> measured;
  float fps = 0.0f;  // the texture's rate
  nlohmann::ordered_json report;
  std::string lines;  // stdout
  std::optional<Error> error;
};

// One input: what it was asked, what it loaded, and what it has to say at the end.
struct InputBake {
  const BakeCommandOptions* o = nullptr;
  std::optional<JobFiles> files;  // loaded while the plugins were still loading
  std::unique_ptr<GraphJob> job;
  std::vector<ReportFoot> feet;  // --feet, parsed against the input's skeleton
  ReportUnits units;             // how its quality report shows lengths (--units)
  std::vector<ClipBake> clips;
  std::vector<fs::path> exrs;  // per clip, when --exr
  std::atomic<std::size_t> clips_left{0};
  std::vector<std::string> warnings;
  std::string lines;
  std::optional<Error> error;
  std::vector<fs::path> written;  // every file written, so that a failure removes them
};

// Per thread: more than an --all-clips bake of the 16-clip walker holds at once (its faults stop
// falling at 16 MiB); a huge page counts in memory only once touched.
constexpr std::size_t thread_heap_reserve = std::size_t{24} << 20;

// What the tasks share: the outcome's rules, the claimed output files and the progress counters.
struct Pipeline {
  static constexpr std::size_t none = std::numeric_limits<std::size_t>::max();
  std::vector<InputBake> inputs;
  BakeOptions bake_options;
  WorkQueue queue;
  // The lowest input that failed: inputs after it cannot change the outcome and are skipped.
  std::atomic<std::size_t> first_failure{none};
  std::mutex claims_mutex;
  std::map<fs::path, std::size_t> claims;  // planned file (canonical) -> the input writing it
  std::atomic<std::size_t> inputs_done{0}, clips{0}, clips_done{0}, frames{0}, frames_done{0};

  bool skipped(std::size_t i) const { return i > first_failure.load(); }
  void fail(std::size_t i, Error error) {
    inputs[i].error = std::move(error);
    std::size_t seen = first_failure.load();
    while (i < seen && !first_failure.compare_exchange_weak(seen, i)) {
    }
  }
};

void load(Pipeline& p, std::size_t i, std::uint64_t order);
void prepare(Pipeline& p, std::size_t i);
void bake_clip(Pipeline& p, std::size_t i, std::size_t k);
void write(Pipeline& p, std::size_t i);

// Loads the input's files; then prepares it, unless the plugins are still loading on another
// thread: then its preparation is queued, and this thread loads the next input meanwhile instead of
// waiting (a two-job bake of 16 inputs waited about 1.2 ms of the plugins' 1.7 ms).
void load(Pipeline& p, std::size_t i, std::uint64_t order) {
  InputBake& in = p.inputs[i];
  if (p.skipped(i)) {
    p.fail(i, Error{"skipped"});
    ++p.inputs_done;
    return;
  }
  in.files = load_job_files(in.o->graph, in.o->input);
  if (node_registry_loaded()) return prepare(p, i);
  p.queue.push(order, [&p, i] { prepare(p, i); });
}

// Compiles the input's graph, picks its clips and checks everything that needs its contents (the
// frame budget, --feet, the texture paths and the files its graph reads); then queues its other
// clips and bakes the first itself.
void prepare(Pipeline& p, std::size_t i) {
  InputBake& in = p.inputs[i];
  const BakeCommandOptions& o = *in.o;
  const auto failed = [&](Error e) {
    p.fail(i, std::move(e));
    ++p.inputs_done;
  };
  if (p.skipped(i)) return failed(Error{"skipped"});
  auto prepared = prepare_graph(std::move(*in.files), o.skin, o.clip, o.fps);
  in.files.reset();
  if (!prepared) return failed(prepared.error());
  in.job = std::move(*prepared);
  const GraphJob& job = *in.job;
  in.warnings = job.document.warnings;
  if (job.clips.empty()) return failed(Error{o.input + ": no clips to bake"});

  std::vector<int> indices;
  if (o.all_clips) {
    for (int c = 0; c < static_cast<int>(job.clips.size()); ++c) indices.push_back(c);
  } else {
    indices.push_back(job.clip);  // --clip, found by prepare_graph
  }
  in.units = report_units(job.target_skeleton(), o.units);
  if (!o.feet.empty()) {
    auto parsed = parse_feet(o.feet, job.target_skeleton(), "--feet");
    if (!parsed) return failed(parsed.error());
    in.feet = std::move(*parsed);
  }
  std::size_t frames = 0;
  std::vector<std::string> names;
  for (const int index : indices) {
    const Clip& clip = job.clips[index];
    const float fps = o.fps > 0.0f ? o.fps : key_rate(clip);
    if (Status s = check_frame_budget(o.input, clip, fps, job.target_skeleton().joint_count()); !s)
      return failed(s.error());
    frames += frame_times(clip, fps).size();
    in.clips.emplace_back().index = index;
    in.clips.back().fps = fps;
    names.push_back(clip.name);
  }

  std::error_code ec;
  if (!o.exr.empty()) {
    auto paths = exr_paths(o.exr, o.all_clips, names);
    if (!paths) return failed(paths.error());
    in.exrs = std::move(*paths);
    for (const auto& e : in.exrs) {
      const bool clash = fs::equivalent(o.input, e, ec) || fs::equivalent(o.graph, e, ec) ||
                         e == fs::path(o.output) ||
                         (!o.report.empty() && e == fs::path(o.report)) ||
                         (!o.html.empty() && e == fs::path(o.html));
      if (clash)
        return failed(Error{e.string() +
                            ": the animation texture would overwrite another file of this bake"});
    }
  }
  // Nothing this input writes may replace a file its graph reads.
  std::vector<fs::path> planned{o.output};
  if (fs::path(o.output).extension() == ".gltf")
    planned.push_back(fs::path(o.output).replace_extension(".bin"));
  planned.insert(planned.end(), in.exrs.begin(), in.exrs.end());
  for (const std::string* side : {&o.report, &o.html})
    if (!side->empty()) planned.emplace_back(*side);
  for (const auto& [read, element] : files_read_by(job.graph_file))
    for (const auto& f : planned)
      if (fs::equivalent(read, f, ec))
        return failed(Error{f.string() + ": would overwrite " + read.string() + ", which " +
                            o.graph + ": " + element + " reads"});

  p.clips += in.clips.size();
  p.frames += frames;
  in.clips_left = in.clips.size();
  for (std::size_t k = 1; k < in.clips.size(); ++k)
    p.queue.push(i, [&p, i, k] { bake_clip(p, i, k); });
  // On the thread that compiled the input: its bake, encode and write then allocate and free in
  // one arena, and the next input on this thread reuses that memory (handed across threads, a
  // 16-input bake took 8-10% more CPU time and 9% more page faults; handing only the write over
  // evens out the threads' ends, yet the two-job bake then took 42.0 against 40.6 ms). Only an
  // input loaded while the plugins were loading was read on another thread.
  bake_clip(p, i, 0);
}

// Compiles (for a clip other than the first), bakes, reduces and measures one clip, and words its
// lines and report entry; the input's last clip writes the input, on the thread that baked it.
void bake_clip(Pipeline& p, std::size_t i, std::size_t k) {
  InputBake& in = p.inputs[i];
  const BakeCommandOptions& o = *in.o;
  const GraphJob& job = *in.job;
  ClipBake& c = in.clips[k];
  const auto body = [&]() -> Status {
    if (p.skipped(i)) return Error{"skipped"};
    const Clip& clip = job.clips[c.index];
    CompiledGraphPtr graph = job.graph;
    if (c.index != job.clip) {
      auto compiled = job.compile_for(c.index);
      if (!compiled) return compiled.error();
      graph = std::move(*compiled);
    }
    BakeResult result = bake(graph, clip, p.bake_options);
    result.clip.name = o.replace ? clip.name : clip.name + o.suffix;
    result.clip.replaces = o.replace ? c.index : -1;
    result.clip.skeleton = job.skeleton;
    result.clip.source_clip = &job.document.clips[c.index];
    std::optional<ReducedBake> reduced;
    if (o.reduce_given) {
      auto r = reduce_bake(
          clip, *graph, &job.graph_file, result, in.feet,
          parse_reduce_options(&o.reduce, o.reduce_contacts_given ? &o.reduce_contacts : nullptr)
              .value());
      if (!r) return Error{o.input + ": " + clip.name + ": " + r.error().message};
      reduced = std::move(*r);
    }
    c.report = {{"source", clip.name},
                {"baked", result.clip.name},
                {"frames", result.clip.times.size()},
                {"duration", clip.duration()},
                {"seconds", result.seconds}};
    // Every node's outputs at every frame: most of the report, and without one, most of a bake's
    // time outside the pool (44% of a 16-input bake's CPU when it was built regardless).
    if (!o.report.empty()) c.report["nodes"] = node_report(*graph, result);
    std::string keys_note;
    if (reduced) {
      c.report["keys"] = {{"before", reduced->keys_before}, {"after", reduced->keys_after}};
      c.report["reduction"] = reduction_json(*reduced, job.target_skeleton());
      keys_note = ", keys " + std::to_string(reduced->keys_before) + " -> " +
                  std::to_string(reduced->keys_after);
    }
    c.lines = o.output + ": \"" + clip.name + "\" -> \"" + result.clip.name + "\", " +
              std::to_string(result.clip.times.size()) + " frames" + keys_note + "\n";
    // Motion quality, source against baked: when a report or a page is asked for, or feet given.
    if (!o.report.empty() || !o.html.empty() || !o.feet.empty()) {
      auto m = measure_bake(clip, *graph, &job.graph_file, result, in.feet);
      if (!m) return Error{o.input + ": " + clip.name + ": " + m.error().message};
      c.report["quality"] = quality_json(m->report, job.target_skeleton(), in.units);
      c.lines += quality_table(m->report, job.target_skeleton(), in.units);
      c.measured = std::move(*m);
    }
    // Encoded here, on every core: encoding was most of writing a file of many clips. Unless a
    // texture or a page still needs them, the frames are freed, and the next clip's bake reuses
    // their memory instead of faulting in fresh pages (a third of an --all-clips bake's CPU).
    auto encoded = encode_clip(job.document, result.clip, o.output, k);
    if (!encoded) return encoded.error();
    c.encoded = std::move(*encoded);
    if (o.exr.empty() && o.html.empty()) LargeVector<Transform>().swap(result.clip.frames);
    c.baked = BakedTask{std::move(graph), std::move(result)};
    return Ok{};
  };
  if (Status s = body(); !s) c.error = s.error();
  ++p.clips_done;
  if (--in.clips_left == 0) write(p, i);
}

// Takes `path` for input `i`; false when another input of this bake already took it.
bool claim(Pipeline& p, std::size_t i, const fs::path& path) {
  const auto key = file_key(path);
  std::lock_guard lock(p.claims_mutex);
  const auto [it, inserted] = p.claims.emplace(key, i);
  return inserted || it->second == i;
}

// Writes the input's glTF, textures, report and page, then releases everything it held.
void write(Pipeline& p, std::size_t i) {
  InputBake& in = p.inputs[i];
  const BakeCommandOptions& o = *in.o;
  const auto body = [&]() -> Status {
    for (const ClipBake& c : in.clips)
      if (c.error) return *c.error;  // the first in clip order
    if (p.skipped(i)) return Error{"skipped"};
    const GraphJob& job = *in.job;
    // A texture's name depends on its clip's: only now can it be checked against the other
    // inputs' files (their outputs, side files and textures are claimed before the pool starts
    // or here).
    for (const fs::path& e : in.exrs)
      if (!claim(p, i, e))
        return Error{e.string() +
                     ": the animation texture would overwrite another file of this bake"};
    std::vector<BakedClip> baked;
    std::vector<EncodedClip> encoded;
    for (ClipBake& c : in.clips) {
      baked.push_back(std::move(c.baked.result.clip));
      encoded.push_back(std::move(*c.encoded));
      in.lines += c.lines;
    }

    if (auto written = write_encoded_gltf(job.document, encoded, o.output); !written)
      return written;
    in.written.emplace_back(o.output);
    if (fs::path(o.output).extension() == ".gltf")  // and its buffer, beside it
      in.written.push_back(fs::path(o.output).replace_extension(".bin"));
    for (std::size_t k = 0; k < in.exrs.size(); ++k) {
      if (auto written =
              write_animation_texture(in.exrs[k], job.target_skeleton(), baked[k], in.clips[k].fps);
          !written)
        return written;
      in.written.push_back(in.exrs[k]);
      char line[64];
      std::snprintf(line, sizeof line, "%g", static_cast<double>(in.clips[k].fps));
      in.lines += in.exrs[k].string() + ": \"" + baked[k].name + "\" -> animation texture, " +
                  std::to_string(baked[k].times.size()) + " frames x " +
                  std::to_string(job.target_skeleton().joint_count()) + " joints at " + line +
                  " fps\n";
    }
    if (!o.report.empty()) {
      nlohmann::ordered_json report;
      report["ikgraph"] = 1;
      report["graph"] = o.graph;
      report["input"] = o.input;
      report["output"] = o.output;
      report["skeleton"] = job.target_skeleton().name;
      report["clips"] = nlohmann::ordered_json::array();
      for (ClipBake& c : in.clips) report["clips"].push_back(std::move(c.report));
      if (auto written = write_file_atomically(o.report, report.dump(2) + "\n", "the report");
          !written)
        return written;
      in.written.emplace_back(o.report);
    }
    if (!o.html.empty()) {
      std::vector<HtmlClip> pages;
      for (std::size_t k = 0; k < in.clips.size(); ++k) {
        const ClipBake& c = in.clips[k];
        pages.push_back(HtmlClip{job.clips[c.index].name, baked[k].name, baked[k].times,
                                 c.measured->source_frames, baked[k].frames, &c.measured->report});
      }
      const std::string title = "ikgraph bake: " + fs::path(o.graph).filename().string() + " on " +
                                fs::path(o.input).filename().string();
      if (auto written = write_file_atomically(
              o.html, html_report(title, job.target_skeleton(), pages, in.units), "the report");
          !written)
        return written;
      in.written.emplace_back(o.html);
      in.lines += o.html + ": quality report page\n";
    }
    return Ok{};
  };
  if (Status s = body(); !s) p.fail(i, s.error());
  // Its frames are written: a long list of inputs must not keep them all.
  in.clips.clear();
  in.clips.shrink_to_fit();
  in.job.reset();
  ++p.inputs_done;
}

}  // namespace

int bake_inputs(std::span<const BakeCommandOptions> inputs, int threads) {
  Pipeline p;
  p.inputs = std::vector<InputBake>(inputs.size());
  const BakeCommandOptions& first = inputs.front();
  p.bake_options.fps = first.fps;
  p.bake_options.timing = !first.report.empty();
  p.bake_options.frames_done = &p.frames_done;
  // Each thread's loads, bakes and writes then fault in 2 MiB at a time, not 4 KiB: an --all-clips
  // bake of a 16-clip file took 2,000 page faults, 270 with this.
  p.queue.on_thread_start([] { (void)reserve_thread_heap(thread_heap_reserve); });
  // The first task loads the plugins, while the other threads load the first inputs (prepare
  // waits for the plugins before it compiles). A plugin that fails is input 0's error.
  p.queue.push(0, [] { (void)node_registry(); });
  // Each thread but one loads an input ahead of the bakes, so that at the end the last inputs bake
  // side by side instead of one thread loading, baking and writing the last input alone.
  const std::size_t ahead = static_cast<std::size_t>(std::max(threads, 1) - 1);
  for (std::size_t i = 0; i < inputs.size(); ++i) {
    p.inputs[i].o = &inputs[i];
    // What every input writes whatever its contents; clashes among these are refused before
    // (check_report_paths), so these claims only guard the textures named later.
    for (const std::string* f : {&inputs[i].output, &inputs[i].report, &inputs[i].html})
      if (!f->empty()) claim(p, i, *f);
    if (fs::path(inputs[i].output).extension() == ".gltf")
      claim(p, i, fs::path(inputs[i].output).replace_extension(".bin"));
    const std::uint64_t order = i > ahead ? i - ahead : 0;
    p.queue.push(order, [&p, i, order] { load(p, i, order); });
  }

  ProgressBar bar;
  const auto draw = [&] {
    bar.update(ProgressCounts{p.inputs_done.load(), inputs.size(), p.clips_done.load(),
                              p.clips.load(), p.frames_done.load(), p.frames.load()});
  };
  const auto remove_written = [&] {
    std::error_code ec;
    for (const InputBake& in : p.inputs)
      for (const fs::path& f : in.written) fs::remove(f, ec);
  };
  try {
    p.queue.run(threads, bar.enabled() ? std::function<void()>(draw) : nullptr);
  } catch (...) {
    remove_written();
    throw;
  }
  bar.clear();

  const std::size_t failed = p.first_failure.load();
  for (std::size_t i = 0; i < p.inputs.size() && i <= failed; ++i)
    print_warnings(p.inputs[i].warnings);
  if (failed != Pipeline::none) {
    remove_written();
    return fail(*p.inputs[failed].error);
  }
  for (const InputBake& in : p.inputs) std::fputs(in.lines.c_str(), stdout);
  return exit_ok;
}

}  // namespace ikg::cli
