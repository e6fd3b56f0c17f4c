// Compiler: checks a parsed graph against a registry, a skeleton and clips; orders and allocates.
#include "ikg/graph/compiler.h"

#include <algorithm>
#include <cmath>
#include <functional>
#include <limits>
#include <map>
#include <nlohmann/json.hpp>
#include <optional>
#include <sstream>
#include <utility>

#include "ikg/graph/baker.h"
#include "ikg/runtime/json_limits.h"
#include "suggest.h"

namespace ikg {

namespace {

using Json = nlohmann::json;

constexpr const char* output_pose_type = "OutputPose";

// The first number in `j` that a float cannot hold (1e39 is a finite double but an infinite
// float), as its path below `j` ("", "[1]", ".scale[0]") and its JSON text; nullopt when all fit.
// Checked before any conversion, so "finite" below can only mean what the user wrote.
std::optional<std::pair<std::string, std::string>> beyond_float(const Json& j) {
  if (j.is_number_float() || j.is_number_integer()) {
    const double v = j.get<double>();
    if (!(std::abs(v) <= static_cast<double>(std::numeric_limits<float>::max())))
      return std::pair<std::string, std::string>{"", j.dump()};
    return std::nullopt;
  }
  if (j.is_array()) {
    for (std::size_t i = 0; i < j.size(); ++i)
      if (auto inner = beyond_float(j[i])) {
        inner->first = "[" + std::to_string(i) + "]" + inner->first;
        return inner;
      }
  } else if (j.is_object()) {
    for (const auto& [key, value] : j.items())
      if (auto inner = beyond_float(value)) {
        inner->first = "." + key + inner->first;
        return inner;
      }
  }
  return std::nullopt;
}

bool read_floats(const Json& j, std::size_t count, float* out) {
  if (!j.is_array() || j.size() != count) return false;
  for (std::size_t i = 0; i < count; ++i) {
    if (!j[i].is_number()) return false;
    out[i] = j[i].get<float>();
    if (!std::isfinite(out[i])) return false;
  }
  return true;
}

std::string range_text(const PinDesc& pin) {
  std::ostringstream s;
  s << "[" << pin.min << ", " << pin.max << "]";
  return s.str();
}

// A baked clip as a clip bound to `skeleton`: every joint's translation, rotation and scale keyed
// at every frame, LINEAR; it spans `source` (its start and end).
Clip keyed_clip(const BakedClip& baked, const Skeleton& skeleton, const Clip& source,
                std::string name) {
  Clip clip;
  clip.name = std::move(name);
  clip.timelines.push_back(baked.times);
  const int joints = skeleton.joint_count();
  const std::size_t frames = baked.times.size();
  for (int j = 0; j < joints; ++j)
    for (const TrackPath path : {TrackPath::translation, TrackPath::rotation, TrackPath::scale}) {
      Track& track = clip.tracks.emplace_back();
      track.node = skeleton.gltf_node[j];
      track.joint = j;
      track.path = path;
      track.interpolation = Interpolation::linear;
      track.values.reserve(frames * track.width());
      for (std::size_t f = 0; f < frames; ++f) {
        const Transform& x = baked.frames[f * joints + j];
        const float* v = path == TrackPath::translation ? x.translation.data()
                         : path == TrackPath::rotation  ? x.rotation.coeffs().data()
                                                        : x.scale.data();
        track.values.insert(track.values.end(), v, v + track.width());
      }
    }
  clip.start = source.start;
  clip.end = source.end;
  prepare(clip);
  return clip;
}

}  // namespace

// The work behind compile(); a class so that NodeCompileContext can reach its state.
class GraphCompiler {
 public:
  GraphCompiler(const GraphFile& file, const CompileTarget& target, const NodeRegistry& registry)
      : file_(file), target_(target), registry_(registry) {}

  Result<CompiledGraphPtr> run();

 private:
  enum class Source : std::uint8_t { default_value, constant, link };

  // One input or parameter of a node, resolved.
  struct Field {
    Source source = Source::default_value;
    PinValue value;               // the constant, typed; Bone and Enum bound to indices
    std::vector<Record> records;  // a List parameter's records, bound
    int link_node = -1;
    int link_output = -1;
    std::int32_t slot = -1;
  };

  struct Work {
    const NodeSpec* spec = nullptr;
    const NodeType* type = nullptr;
    std::vector<Field> inputs;  // per descriptor input
    std::vector<Field> params;  // per descriptor parameter
    std::vector<std::int32_t> output_slots;
    bool fields_ok = true;
    int order = -1;
  };

  struct Message {
    int node;  // file order; graph-level messages sort last
    int sequence;
    std::string text;
  };

  class Binder;

  void error(int node, std::string_view field, std::string_view message) {
    std::string text = file_.name;
    text.append(": nodes");
    if (node >= 0) text.append(".").append(file_.nodes[node].id);
    if (!field.empty()) text.append(".").append(field);
    text.append(": ").append(message);
    messages_.push_back({node < 0 ? std::numeric_limits<int>::max() : node,
                         static_cast<int>(messages_.size()), std::move(text)});
  }

  void resolve_types();
  void resolve_fields(int node);
  bool parse_json(int node, const NodeField& field, nlohmann::json& out);
  bool parse_constant(int node, const PinDesc& pin, const NodeField& field, PinValue& out);
  bool parse_records(int node, const PinDesc& pin, const NodeField& field,
                     std::vector<Record>& out);
  bool bind_constant(int node, const PinDesc& pin, std::string_view field, PinValue& value);
  void resolve_links();
  bool check_output_count();
  bool check_cycles();
  void order_and_allocate();
  void compile_nodes(bool slots_valid);
  std::int32_t allocate(PinType type, const PinValue& value);
  const Clip* incoming_clip(int node, int input, std::string_view field);

  const GraphFile& file_;
  const CompileTarget& target_;
  const NodeRegistry& registry_;
  std::vector<Work> work_;
  std::vector<Message> messages_;
  std::vector<std::unique_ptr<Node>> nodes_;
  std::vector<int> schedule_;
  int output_node_ = -1;
  ValueStore initial_;
  int pose_count_ = 0;
  bool slots_valid_ = false;
  // incoming_clip()'s clips, by the output they were baked from (node, output).
  std::map<std::pair<int, int>, std::unique_ptr<const Clip>> incoming_;
};

// NodeCompileContext for one node: hands out its slots and bound parameters.
class GraphCompiler::Binder final : public NodeCompileContext {
 public:
  Binder(GraphCompiler& c, int node) : c_(c), node_(node), work_(c.work_[node]) {}

  const Skeleton& skeleton() const override { return *c_.target_.skeleton; }
  std::span<const Clip> clips() const override { return c_.target_.clips; }
  const Clip* main_clip() const override {
    const int i = c_.target_.main_clip;
    return i >= 0 && i < static_cast<int>(c_.target_.clips.size()) ? &c_.target_.clips[i] : nullptr;
  }
  std::string_view node_id() const override { return work_.spec->id; }

  std::span<const Record> records(std::string_view list) const override {
    const int i = descriptor().find_param(list);
    assert(i >= 0 && descriptor().params[i].type == PinType::list && "records(): not a List");
    return work_.params[i].records;
  }
  bool given(std::string_view input) const override {
    const int i = descriptor().find_input(input);
    assert(i >= 0 && "given(): not an input of this node");
    return work_.inputs[i].source != Source::default_value;
  }
  bool linked(std::string_view input) const override {
    const int i = descriptor().find_input(input);
    assert(i >= 0 && "linked(): not an input of this node");
    return work_.inputs[i].source == Source::link;
  }
  const PinValue* constant(std::string_view input) const override {
    const int i = descriptor().find_input(input);
    assert(i >= 0 && "constant(): not an input of this node");
    return work_.inputs[i].source == Source::link ? nullptr : &work_.inputs[i].value;
  }
  bool param_given(std::string_view param) const override {
    const int i = descriptor().find_param(param);
    assert(i >= 0 && "param_given(): not a parameter of this node");
    return work_.params[i].source != Source::default_value;
  }
  std::filesystem::path resolve(std::string_view path) const override {
    const std::filesystem::path p(path);
    if (p.empty() || p.is_absolute() || c_.file_.folder.empty()) return p;
    return c_.file_.folder / p;
  }
  void error(std::string_view field, std::string_view message) override {
    c_.error(node_, field, message);
  }
  const Clip* incoming_clip(std::string_view input, std::string_view field) override {
    const int i = descriptor().find_input(input);
    assert(i >= 0 && descriptor().inputs[i].type == PinType::pose && "incoming_clip(): no Pose");
    return i < 0 ? nullptr : c_.incoming_clip(node_, i, field);
  }

 protected:
  std::int32_t input_slot(std::string_view name, PinType type) override {
    const int i = descriptor().find_input(name);
    assert(i >= 0 && descriptor().inputs[i].type == type && "input(): undeclared pin or type");
    (void)type;
    return i < 0 ? -1 : work_.inputs[i].slot;
  }
  std::int32_t output_slot(std::string_view name, PinType type) override {
    const int i = descriptor().find_output(name);
    assert(i >= 0 && descriptor().outputs[i].type == type && "output(): undeclared pin or type");
    (void)type;
    return i < 0 || work_.output_slots.empty() ? -1 : work_.output_slots[i];
  }
  const PinValue& param_value(std::string_view name, PinType type) const override {
    const int i = descriptor().find_param(name);
    assert(i >= 0 && descriptor().params[i].type == type && "param(): undeclared or wrong type");
    (void)type;
    return work_.params[i].value;
  }

 private:
  const NodeDescriptor& descriptor() const { return *work_.type->descriptor; }
  GraphCompiler& c_;
  int node_;
  Work& work_;
};

void GraphCompiler::resolve_types() {
  std::vector<std::string> type_names;
  for (const NodeType& t : registry_.types()) type_names.push_back(t.descriptor->type);
  work_.resize(file_.nodes.size());
  for (std::size_t i = 0; i < file_.nodes.size(); ++i) {
    Work& w = work_[i];
    w.spec = &file_.nodes[i];
    if (w.spec->type.empty()) {
      error(static_cast<int>(i), "type", "missing node type");
      continue;
    }
    w.type = registry_.find(w.spec->type);
    if (w.type == nullptr) {
      error(static_cast<int>(i), "type",
            "unknown node type \"" + w.spec->type +
                "\" (nearest: " + detail::nearest_names(w.spec->type, type_names) + ")");
    }
  }
}

bool GraphCompiler::bind_constant(int node, const PinDesc& pin, std::string_view field,
                                  PinValue& value) {
  if (pin.type == PinType::bone) {
    const auto& name = std::get<std::string>(value);
    if (name.empty()) {
      // "" is "no bone", which only an optional bone may be: a node reads a required one as bound.
      value = std::int32_t{-1};
      if (!pin.required()) return true;
      error(node, field, "empty bone name (a required Bone: " + pin.doc + ")");
      return false;
    }
    const Skeleton& skeleton = *target_.skeleton;
    const int joint = skeleton.find(name);
    if (joint < 0) {
      error(node, field,
            "bone \"" + name + "\" not in skeleton \"" + skeleton.name +
                "\" (nearest: " + detail::nearest_names(name, skeleton.names) + ")");
      value = std::int32_t{-1};
      return false;
    }
    value = std::int32_t{joint};
    return true;
  }
  if (pin.type == PinType::enum_) {
    const auto& name = std::get<std::string>(value);
    const auto it = std::find(pin.enum_values.begin(), pin.enum_values.end(), name);
    if (it == pin.enum_values.end()) {
      error(node, field,
            shortened(Json(name).dump()) + " is not one of: " + detail::join(pin.enum_values));
      value = std::int32_t{0};
      return false;
    }
    value = static_cast<std::int32_t>(it - pin.enum_values.begin());
  }
  return true;
}

bool GraphCompiler::parse_json(int node, const NodeField& field, Json& out) {
  // A GraphFile built in code has not been through the graph file's depth check.
  if (auto why = json_depth_problem(field.literal)) {
    error(node, field.key, *why);
    return false;
  }
  try {
    out = Json::parse(field.literal);
    return true;
  } catch (const Json::exception&) {  // a syntax error, or a number beyond double
    error(node, field.key, "unreadable constant " + shortened(field.literal));
    return false;
  }
}

bool GraphCompiler::parse_constant(int node, const PinDesc& pin, const NodeField& field,
                                   PinValue& out) {
  Json j;
  if (!parse_json(node, field, j)) return false;
  auto wrong = [&](const std::string& expected) {
    error(node, field.key, "expected " + expected + ", got " + shortened(field.literal));
    return false;
  };
  if (pin.type == PinType::float_ || pin.type == PinType::vec3 || pin.type == PinType::quat ||
      pin.type == PinType::transform) {
    if (auto beyond = beyond_float(j)) {
      error(node, field.key + beyond->first,
            beyond->second + " is out of float range (magnitude at most 3.4e38)");
      return false;
    }
  }
  switch (pin.type) {
    case PinType::pose:
      return wrong("a link to a pose (\"@id\"): a Pose cannot be a constant");
    case PinType::float_: {
      if (!j.is_number()) return wrong("a Float");
      const float v = j.get<float>();
      if (!std::isfinite(v)) return wrong("a finite Float");
      if (!(v >= pin.min && v <= pin.max)) {
        error(node, field.key,
              field.literal + " is out of range " + range_text(pin) +
                  (pin.units.empty() || pin.units == "1" ? "" : " " + pin.units));
        return false;
      }
      out = v;
      return true;
    }
    case PinType::int_: {
      if (!j.is_number_integer()) return wrong("an Int");
      // An unsigned beyond long long read as one wraps (18446744073709551615 is -1).
      const long long v = j.is_number_unsigned() && j.get<unsigned long long>() > 0xffffffffULL
                              ? std::numeric_limits<long long>::max()
                              : j.get<long long>();
      // The pin's range within an Int's: an unbounded pin still holds only 32 bits.
      const double lo =
          std::max(static_cast<double>(pin.min), double(std::numeric_limits<std::int32_t>::min()));
      const double hi =
          std::min(static_cast<double>(pin.max), double(std::numeric_limits<std::int32_t>::max()));
      if (!(static_cast<double>(v) >= lo && static_cast<double>(v) <= hi)) {
        error(node, field.key,
              field.literal + " is out of range [" + std::to_string(std::llround(std::ceil(lo))) +
                  ", " + std::to_string(std::llround(std::floor(hi))) + "]");
        return false;
      }
      out = static_cast<std::int32_t>(v);
      return true;
    }
    case PinType::bool_:
      if (!j.is_boolean()) return wrong("a Bool (true or false)");
      out = j.get<bool>();
      return true;
    case PinType::vec3: {
      Vec3 v;
      if (!read_floats(j, 3, v.data())) return wrong("a Vec3 [x, y, z]");
      out = v;
      return true;
    }
    case PinType::quat: {
      float q[4];
      if (!read_floats(j, 4, q)) return wrong("a Quat [x, y, z, w]");
      Quat v(q[3], q[0], q[1], q[2]);
      if (!(v.norm() > 1e-6f)) return wrong("a Quat of non-zero length");
      out = v.normalized();
      return true;
    }
    case PinType::transform: {
      if (!j.is_object()) return wrong("a Transform {\"translation\", \"rotation\", \"scale\"}");
      Transform t;
      for (const auto& [key, value] : j.items()) {
        float q[4];
        if (key == "translation" && read_floats(value, 3, t.translation.data())) continue;
        if (key == "scale" && read_floats(value, 3, t.scale.data())) continue;
        if (key == "rotation" && read_floats(value, 4, q) &&
            Quat(q[3], q[0], q[1], q[2]).norm() > 1e-6f) {
          t.rotation = Quat(q[3], q[0], q[1], q[2]).normalized();
          continue;
        }
        return wrong(
            "a Transform {\"translation\": [x, y, z], \"rotation\": [x, y, z, w], \"scale\": "
            "[x, y, z]}");
      }
      out = t;
      return true;
    }
    case PinType::bone:
      if (!j.is_string()) return wrong("a bone name");
      out = j.get<std::string>();
      return bind_constant(node, pin, field.key, out);
    case PinType::enum_:
      if (!j.is_string()) return wrong("one of: " + detail::join(pin.enum_values));
      out = j.get<std::string>();
      return bind_constant(node, pin, field.key, out);
    case PinType::list:
      return wrong("a List of records");  // parse_records() reads lists
    case PinType::string:
      // Name-or-index fields ("clip": 2) take a non-negative integer as its decimal text.
      if (j.is_number_unsigned()) {
        out = std::to_string(j.get<unsigned long long>());
        return true;
      }
      if (!j.is_string()) return wrong("a String");
      out = j.get<std::string>();
      return true;
  }
  return false;
}

// A List: an array of objects, each key one of the list's fields, each value parsed and bound as
// that field's constant; fields left out take their defaults, required ones are reported. Messages
// name the element and field: "limits[1].axis".
bool GraphCompiler::parse_records(int node, const PinDesc& pin, const NodeField& field,
                                  std::vector<Record>& out) {
  Json j;
  if (!parse_json(node, field, j)) return false;
  std::vector<std::string> names;
  for (const PinDesc& f : pin.fields) names.push_back(f.name);
  if (!j.is_array() ||
      !std::all_of(j.begin(), j.end(), [](const Json& e) { return e.is_object(); })) {
    error(node, field.key,
          "expected a List: an array of objects with fields " + detail::join(names) + ", got " +
              shortened(field.literal));
    return false;
  }
  bool ok = true;
  for (std::size_t r = 0; r < j.size(); ++r) {
    const std::string where = field.key + "[" + std::to_string(r) + "]";
    Record record{&pin, std::vector<PinValue>(pin.fields.size()),
                  std::vector<std::uint8_t>(pin.fields.size(), 0), static_cast<int>(r)};
    std::vector<std::uint8_t>& given = record.given;
    for (const auto& [key, value] : j[r].items()) {
      const int f = pin.find_field(key);
      if (f < 0) {
        error(node, where + "." + key,
              "unknown field \"" + key + "\" (it has: " + detail::join(names) + ")");
        ok = false;
        continue;
      }
      given[f] = 1;
      const NodeField element{where + "." + key, std::nullopt, value.dump()};
      if (!parse_constant(node, pin.fields[f], element, record.values[f])) ok = false;
    }
    for (std::size_t f = 0; f < pin.fields.size(); ++f) {
      if (given[f]) continue;
      const PinDesc& d = pin.fields[f];
      if (d.required()) {
        error(node, where + "." + d.name,
              "missing required field (" + std::string(to_string(d.type)) + ": " + d.doc + ")");
        ok = false;
        continue;
      }
      record.values[f] = d.default_value;
      if (!bind_constant(node, d, where + "." + d.name, record.values[f])) ok = false;
    }
    out.push_back(std::move(record));
  }
  return ok;
}

void GraphCompiler::resolve_fields(int node) {
  Work& w = work_[node];
  const NodeDescriptor& d = *w.type->descriptor;
  w.inputs.resize(d.inputs.size());
  w.params.resize(d.params.size());
  w.output_slots.assign(d.outputs.size(), -1);
  std::vector<std::uint8_t> given_input(d.inputs.size(), 0), given_param(d.params.size(), 0);

  for (const NodeField& field : w.spec->fields) {
    const int in = d.find_input(field.key);
    const int param = d.find_param(field.key);
    if (in < 0 && param < 0) {
      std::vector<std::string> names;
      for (const PinDesc& p : d.inputs) names.push_back(p.name);
      for (const PinDesc& p : d.params) names.push_back(p.name);
      error(node, field.key,
            "unknown pin or parameter \"" + field.key + "\" of " + d.type +
                " (it has: " + (names.empty() ? std::string("none") : detail::join(names)) + ")");
      w.fields_ok = false;
      continue;
    }
    if (in >= 0) {
      given_input[in] = 1;
      Field& f = w.inputs[in];
      if (field.link) {
        f.source = Source::link;  // resolved in resolve_links(), when every type is known
        continue;
      }
      f.source = Source::constant;
      if (!parse_constant(node, d.inputs[in], field, f.value)) w.fields_ok = false;
    } else {
      given_param[param] = 1;
      Field& f = w.params[param];
      if (field.link) {
        error(node, field.key,
              "parameter \"" + field.key + "\" cannot be linked: it is fixed at compile (a " +
                  to_string(d.params[param].type) + " constant)");
        w.fields_ok = false;
        continue;
      }
      f.source = Source::constant;
      const bool parsed = d.params[param].type == PinType::list
                              ? parse_records(node, d.params[param], field, f.records)
                              : parse_constant(node, d.params[param], field, f.value);
      if (!parsed) w.fields_ok = false;
    }
  }

  auto defaults = [&](const std::vector<PinDesc>& pins, std::vector<Field>& fields,
                      const std::vector<std::uint8_t>& given, const char* kind) {
    for (std::size_t i = 0; i < pins.size(); ++i) {
      if (given[i]) continue;
      if (pins[i].required()) {
        error(node, pins[i].name,
              std::string("missing required ") + kind + " (" + to_string(pins[i].type) + ": " +
                  pins[i].doc + ")");
        w.fields_ok = false;
        continue;
      }
      fields[i].value = pins[i].default_value;
      if (!bind_constant(node, pins[i], pins[i].name, fields[i].value)) w.fields_ok = false;
    }
  };
  defaults(d.inputs, w.inputs, given_input, "input");
  defaults(d.params, w.params, given_param, "parameter");
}

void GraphCompiler::resolve_links() {
  for (std::size_t n = 0; n < work_.size(); ++n) {
    Work& w = work_[n];
    if (w.type == nullptr) continue;
    const NodeDescriptor& d = *w.type->descriptor;
    for (const NodeField& field : w.spec->fields) {
      if (!field.link) continue;
      const int in = d.find_input(field.key);
      if (in < 0) continue;  // reported: unknown pin, or a linked parameter
      Field& f = w.inputs[in];
      const Link& link = *field.link;
      const std::string text = "@" + link.node + (link.pin.empty() ? "" : "." + link.pin);
      const int source = file_.find(link.node);
      if (source < 0) {
        std::vector<std::string> ids;
        for (const NodeSpec& s : file_.nodes) ids.push_back(s.id);
        error(static_cast<int>(n), field.key,
              "link " + text + ": no node \"" + link.node +
                  "\" (nearest: " + detail::nearest_names(link.node, ids) + ")");
        w.fields_ok = false;
        continue;
      }
      const Work& src = work_[source];
      if (src.type == nullptr) {  // its unknown type is reported
        w.fields_ok = false;
        continue;
      }
      const NodeDescriptor& sd = *src.type->descriptor;
      int output = 0;
      if (link.pin.empty()) {
        if (sd.outputs.empty()) {
          error(static_cast<int>(n), field.key,
                "link " + text + ": node \"" + link.node + "\" (" + sd.type + ") has no outputs");
          w.fields_ok = false;
          continue;
        }
      } else {
        output = sd.find_output(link.pin);
        if (output < 0) {
          std::vector<std::string> names;
          for (const PinDesc& p : sd.outputs) names.push_back(p.name);
          error(static_cast<int>(n), field.key,
                "link " + text + ": node \"" + link.node + "\" (" + sd.type + ") has no output \"" +
                    link.pin + "\" (outputs: " +
                    (names.empty() ? std::string("none") : detail::join(names)) + ")");
          w.fields_ok = false;
          continue;
        }
      }
      const PinType from = sd.outputs[output].type;
      const PinType to = d.inputs[in].type;
      if (from != to) {
        error(static_cast<int>(n), field.key,
              "link " + text + " is a " + to_string(from) + ", input \"" + field.key +
                  "\" takes a " + to_string(to));
        w.fields_ok = false;
        continue;
      }
      f.link_node = source;
      f.link_output = output;
    }
  }
}

bool GraphCompiler::check_output_count() {
  int first = -1;
  bool ok = true;
  for (std::size_t n = 0; n < work_.size(); ++n) {
    if (work_[n].type == nullptr || work_[n].type->descriptor->type != output_pose_type) continue;
    if (first < 0) {
      first = static_cast<int>(n);
    } else {
      error(static_cast<int>(n), "",
            std::string("a second ") + output_pose_type + " (the first is \"" +
                file_.nodes[first].id + "\"; a graph has exactly one)");
      ok = false;
    }
  }
  if (first < 0) {
    error(-1, "", std::string("no ") + output_pose_type + " node (a graph has exactly one)");
    return false;
  }
  output_node_ = first;
  return ok;
}

bool GraphCompiler::check_cycles() {
  // Tarjan's strongly connected components over "reads from" edges, in file order; every
  // component with a loop is one cycle message, on its first node in file order.
  const int n = static_cast<int>(work_.size());
  auto sources = [&](int v) {
    std::vector<std::pair<int, int>> out;  // (source node, input index)
    if (work_[v].type == nullptr) return out;
    for (std::size_t i = 0; i < work_[v].inputs.size(); ++i) {
      if (work_[v].inputs[i].link_node >= 0)
        out.emplace_back(work_[v].inputs[i].link_node, static_cast<int>(i));
    }
    return out;
  };
  std::vector<int> index(n, -1), low(n, 0), component(n, -1);
  std::vector<std::uint8_t> on_stack(n, 0);
  std::vector<int> stack;
  int counter = 0, components = 0;
  std::function<void(int)> visit = [&](int v) {
    index[v] = low[v] = counter++;
    stack.push_back(v);
    on_stack[v] = 1;
    for (auto [w, pin] : sources(v)) {
      if (index[w] < 0) {
        visit(w);
        low[v] = std::min(low[v], low[w]);
      } else if (on_stack[w]) {
        low[v] = std::min(low[v], index[w]);
      }
    }
    if (low[v] == index[v]) {
      int w;
      do {
        w = stack.back();
        stack.pop_back();
        on_stack[w] = 0;
        component[w] = components;
      } while (w != v);
      ++components;
    }
  };
  for (int v = 0; v < n; ++v) {
    if (index[v] < 0) visit(v);
  }

  bool ok = true;
  std::vector<std::uint8_t> reported(components, 0);
  for (int v = 0; v < n; ++v) {
    const int c = component[v];
    if (reported[c]) continue;
    // A loop: a node reading itself, or a component of more than one node.
    bool loop = false;
    for (auto [w, pin] : sources(v)) loop |= component[w] == c;
    if (!loop) continue;
    reported[c] = 1;
    ok = false;
    // Walk one cycle from v: at each node follow the first input that stays in the component and
    // can get back to v, found by a search limited to the component.
    std::vector<int> path{v};
    std::vector<int> first_pin;
    std::vector<std::uint8_t> seen(n, 0);
    std::function<bool(int)> back_to_v = [&](int u) -> bool {
      for (auto [w, pin] : sources(u)) {
        if (component[w] != c) continue;
        if (w == v) {
          first_pin.push_back(pin);
          return true;
        }
        if (seen[w]) continue;
        seen[w] = 1;
        path.push_back(w);
        first_pin.push_back(pin);
        if (back_to_v(w)) return true;
        path.pop_back();
        first_pin.pop_back();
      }
      return false;
    };
    back_to_v(v);
    // path[k] reads path[k+1] and the last reads v: data flows the other way. Print it as it
    // flows, from v.
    std::string text = "cycle: " + file_.nodes[v].id;
    for (std::size_t k = path.size() - 1; k >= 1; --k) text += " -> " + file_.nodes[path[k]].id;
    text += " -> " + file_.nodes[v].id;
    const PinDesc& pin = work_[v].type->descriptor->inputs[first_pin.front()];
    error(v, pin.name, text + " (each feeds the next; a graph must be acyclic)");
  }
  return ok;
}

std::int32_t GraphCompiler::allocate(PinType type, const PinValue& value) {
  auto put = [&](auto& buffer, const auto& v) {
    buffer.push_back(v);
    return static_cast<std::int32_t>(buffer.size() - 1);
  };
  const bool has = !std::holds_alternative<std::monostate>(value);
  switch (storage_of(type)) {
    case Storage::floats:
      return put(initial_.floats, has ? std::get<float>(value) : 0.0f);
    case Storage::ints: {
      std::int32_t v = 0;
      if (type == PinType::bool_ && has)
        v = std::get<bool>(value) ? 1 : 0;
      else if (has)
        v = std::get<std::int32_t>(value);
      else if (type == PinType::bone)
        v = -1;
      return put(initial_.ints, v);
    }
    case Storage::vec3s:
      return put(initial_.vec3s, has ? std::get<Vec3>(value) : Vec3::Zero());
    case Storage::quats:
      return put(initial_.quats, has ? std::get<Quat>(value) : Quat::Identity());
    case Storage::transforms:
      return put(initial_.transforms, has ? std::get<Transform>(value) : Transform{});
    case Storage::poses:
      return pose_count_++;
    case Storage::none:
      return -1;
  }
  return -1;
}

void GraphCompiler::order_and_allocate() {
  // Depth-first from the output through inputs in declaration order: producers before consumers,
  // the same order on every run. The live nodes come first; culled ones after, for their slots.
  const int n = static_cast<int>(work_.size());
  std::vector<int> order;
  std::vector<std::uint8_t> visited(n, 0);
  std::function<void(int)> visit = [&](int v) {
    visited[v] = 1;
    for (const Field& f : work_[v].inputs) {
      if (f.link_node >= 0 && !visited[f.link_node]) visit(f.link_node);
    }
    order.push_back(v);
  };
  visit(output_node_);
  const std::size_t live = order.size();
  for (int v = 0; v < n; ++v) {
    if (!visited[v]) visit(v);
  }

  // Consumers of each pose output among live nodes: a pose is overwritten in place only when its
  // producer feeds nothing else.
  std::vector<std::vector<int>> consumers(n);
  for (int v = 0; v < n; ++v) consumers[v].assign(work_[v].output_slots.size(), 0);
  for (std::size_t k = 0; k < live; ++k) {
    for (const Field& f : work_[order[k]].inputs) {
      if (f.link_node >= 0) ++consumers[f.link_node][f.link_output];
    }
  }

  for (std::size_t k = 0; k < order.size(); ++k) {
    Work& w = work_[order[k]];
    const NodeDescriptor& d = *w.type->descriptor;
    if (k < live) {
      w.order = static_cast<int>(k);
      schedule_.push_back(order[k]);
    }
    for (std::size_t i = 0; i < d.inputs.size(); ++i) {
      Field& f = w.inputs[i];
      f.slot = f.link_node >= 0 ? work_[f.link_node].output_slots[f.link_output]
                                : allocate(d.inputs[i].type, f.value);
    }
    for (std::size_t o = 0; o < d.outputs.size(); ++o) {
      const PinDesc& pin = d.outputs[o];
      if (k < live && !pin.in_place_of.empty()) {
        const Field& in = w.inputs[d.find_input(pin.in_place_of)];
        if (in.link_node >= 0 && consumers[in.link_node][in.link_output] == 1) {
          w.output_slots[o] = in.slot;
          continue;
        }
      }
      w.output_slots[o] = allocate(pin.type, PinValue{});
    }
  }
}

const Clip* GraphCompiler::incoming_clip(int node, int input, std::string_view field) {
  const Field& in = work_[node].inputs[input];
  if (!slots_valid_ || in.link_node < 0) return nullptr;  // broken links: reported already
  const auto key = std::pair{in.link_node, in.link_output};
  if (const auto found = incoming_.find(key); found != incoming_.end()) return found->second.get();
  const int main = target_.main_clip;
  if (main < 0 || main >= static_cast<int>(target_.clips.size())) {
    error(node, field, "the target has no clip being baked to take the incoming pose over");
    return nullptr;
  }
  // The nodes the input depends on, in file order, and an OutputPose that reads it: compiled and
  // baked over the clip as a graph of their own.
  std::vector<std::uint8_t> needed(work_.size(), 0);
  std::vector<int> pending{in.link_node};
  while (!pending.empty()) {
    const int v = pending.back();
    pending.pop_back();
    if (needed[v]) continue;
    needed[v] = 1;
    for (const Field& f : work_[v].inputs)
      if (f.link_node >= 0) pending.push_back(f.link_node);
  }
  GraphFile upstream;
  upstream.name = file_.name;
  upstream.folder = file_.folder;
  upstream.version = file_.version;
  for (std::size_t v = 0; v < work_.size(); ++v)
    if (needed[v]) upstream.nodes.push_back(file_.nodes[v]);
  NodeSpec& out = upstream.nodes.emplace_back();
  out.id = "incoming";
  while (file_.find(out.id) >= 0) out.id += "_";
  out.type = "OutputPose";
  out.fields.push_back(
      NodeField{"pose",
                Link{file_.nodes[in.link_node].id,
                     work_[in.link_node].type->descriptor->outputs[in.link_output].name},
                ""});
  auto compiled = compile(upstream, target_, registry_);
  if (!compiled) {
    error(node, field, "the nodes before it do not compile, so the pose reaching it is unknown");
    return nullptr;
  }
  const Clip& clip = target_.clips[main];
  // At the frames the graph itself will be baked at: the plan then sees, at each of them, the pose
  // the node will receive, also when the nodes before it are not linear in their input or carry
  // state from frame to frame.
  BakeOptions options;
  options.fps = target_.fps > 0.0f ? target_.fps : key_rate(clip);
  if (auto why = bake_too_large(clip, options.fps, target_.skeleton->joint_count())) {
    error(node, field,
          "the pose reaching it cannot be baked over clip \"" + clip.name + "\": " + *why);
    return nullptr;
  }
  const BakeResult baked = bake(*compiled, clip, options);
  auto& made = incoming_[key];
  made = std::make_unique<const Clip>(keyed_clip(
      baked.clip, *target_.skeleton, clip, clip.name + " reaching nodes." + file_.nodes[node].id));
  return made.get();
}

void GraphCompiler::compile_nodes(bool slots_valid) {
  slots_valid_ = slots_valid;
  nodes_.resize(work_.size());
  for (std::size_t n = 0; n < work_.size(); ++n) {
    Work& w = work_[n];
    if (w.type == nullptr || !w.fields_ok) continue;
    if (!slots_valid) {
      // Still run the node's own checks (bones, chains) so that one run reports everything.
      for (Field& f : w.inputs) f.slot = -1;
    }
    nodes_[n] = w.type->factory();
    Binder binder(*this, static_cast<int>(n));
    nodes_[n]->compile(binder);
  }
}

Result<CompiledGraphPtr> GraphCompiler::run() {
  assert(target_.skeleton != nullptr);
  resolve_types();
  for (std::size_t n = 0; n < work_.size(); ++n) {
    if (work_[n].type != nullptr) resolve_fields(static_cast<int>(n));
  }
  resolve_links();
  const bool one_output = check_output_count();
  const bool acyclic = check_cycles();
  const bool structure_ok = one_output && acyclic && messages_.empty();
  if (structure_ok) order_and_allocate();
  compile_nodes(structure_ok);

  if (!messages_.empty()) {
    std::stable_sort(messages_.begin(), messages_.end(), [](const Message& a, const Message& b) {
      return a.node != b.node ? a.node < b.node : a.sequence < b.sequence;
    });
    std::string text;
    for (const Message& m : messages_) {
      if (!text.empty()) text += '\n';
      text += m.text;
    }
    return Error{std::move(text)};
  }

  auto graph = std::make_shared<CompiledGraph>();
  graph->file_ = file_.name;
  graph->doc_ = file_.doc;
  graph->skeleton_ = target_.skeleton;
  graph->clips_ = target_.clips;
  graph->nodes_.resize(work_.size());
  for (std::size_t n = 0; n < work_.size(); ++n) {
    Work& w = work_[n];
    CompiledNode& c = graph->nodes_[n];
    c.id = w.spec->id;
    c.doc = w.spec->doc;
    c.type = w.type;
    c.node = std::move(nodes_[n]);
    c.order = w.order;
    c.output_slots = w.output_slots;
    for (const Field& f : w.inputs) c.inputs.push_back({f.link_node, f.link_output, f.slot});
  }
  graph->schedule_ = std::move(schedule_);
  graph->output_node_ = output_node_;
  graph->output_pose_slot_ = work_[output_node_].inputs[0].slot;
  graph->initial_ = std::move(initial_);
  graph->pose_count_ = pose_count_;
  for (auto& [output, clip] : incoming_) graph->incoming_clips_.push_back(std::move(clip));
  return CompiledGraphPtr(std::move(graph));
}

int CompiledGraph::find_node(std::string_view id) const {
  for (std::size_t i = 0; i < nodes_.size(); ++i) {
    if (nodes_[i].id == id) return static_cast<int>(i);
  }
  return -1;
}

Result<CompiledGraphPtr> compile(const GraphFile& graph, const CompileTarget& target,
                                 const NodeRegistry& registry) {
  if (target.skeleton == nullptr) return Error{graph.name + ": no skeleton to compile against"};
  return GraphCompiler(graph, target, registry).run();
}

Result<CompiledGraphPtr> compile_file(const std::filesystem::path& path,
                                      const CompileTarget& target, const NodeRegistry& registry) {
  Result<GraphFile> file = load_graph(path);
  if (!file) return file.error();
  return compile(*file, target, registry);
}

std::vector<std::string> error_lines(const Error& error) {
  std::vector<std::string> lines;
  std::istringstream s(error.message);
  for (std::string line; std::getline(s, line);) lines.push_back(line);
  return lines;
}

}  // namespace ikg
