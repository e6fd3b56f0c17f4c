#include "html_report.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <vector>

#include "ikg/runtime/forward_kinematics.h"

namespace ikg::cli {
namespace {

constexpr double plot_width = 760.0;
constexpr double left = 60.0, right = 24.0;
constexpr double panel_height = 120.0, panel_top = 26.0, panel_bottom = 26.0;

std::string num(double v) {
  char b[32];
  std::snprintf(b, sizeof b, "%.1f", std::abs(v) < 0.05 ? 0.0 : v);  // no "-0.0"
  return b;
}

std::string fmt(const char* f, double v) {
  char b[64];
  std::snprintf(b, sizeof b, f, v);
  return b;
}

std::string escape(const std::string& s) {
  std::string out;
  for (char c : s) {
    switch (c) {
      case '&':
        out += "&amp;";
        break;
      case '<':
        out += "&lt;";
        break;
      case '>':
        out += "&gt;";
        break;
      case '"':
        out += "&quot;";
        break;
      case '\'':
        out += "&#39;";
        break;
      default:
        out += c;
    }
  }
  return out;
}

// Ticks at 1, 2 or 5 × 10^k, about four over the range.
std::vector<double> ticks(double lo, double hi) {
  const double span = hi - lo;
  const double raw = span / 4.0;
  const double p = std::pow(10.0, std::floor(std::log10(raw)));
  double step = p;
  for (double m : {1.0, 2.0, 5.0, 10.0})
    if (m * p >= raw) {
      step = m * p;
      break;
    }
  std::vector<double> out;
  for (double t = std::ceil(lo / step) * step; t <= hi + 1e-9 * span; t += step)
    out.push_back(std::abs(t) < 1e-12 * step ? 0.0 : t);
  return out;
}

std::string tick_label(double v, double step) {
  const int decimals = std::clamp(int(std::ceil(-std::log10(step) + 1e-9)), 0, 4);
  char b[32];
  std::snprintf(b, sizeof b, "%.*f", decimals, v);
  return b;
}

// A contact as frame ranges: one, or two when it wraps around the end of a looping clip.
std::vector<std::pair<int, int>> ranges(int first, int last, int frames) {
  if (last >= first) return {{first, last}};
  return {{first, frames - 1}, {0, last}};
}

struct Series {
  std::string name;  // the foot
  const std::vector<float>* source;
  const std::vector<float>* baked;
  std::vector<std::pair<int, int>> contacts;
};

// One panel per foot, stacked: time on x, the value (scaled to display units) on y.
std::string line_plot(const std::string& id, const std::string& title, const std::string& units,
                      double scale, std::span<const float> times, const std::vector<Series>& feet) {
  const double height = feet.size() * (panel_top + panel_height + panel_bottom) + 4.0;
  std::string s = "<h3>" + escape(title) + "</h3>\n<svg id=\"" + id + "\" class=\"plot\" width=\"" +
                  num(plot_width) + "\" height=\"" + num(height) + "\" viewBox=\"0 0 " +
                  num(plot_width) + " " + num(height) + "\" role=\"img\">\n";
  const double t0 = times.front(), t1 = times.back();
  const double w = plot_width - left - right;
  auto x_of = [&](double t) { return left + (t - t0) / std::max(t1 - t0, 1e-9) * w; };
  for (std::size_t k = 0; k < feet.size(); ++k) {
    const Series& f = feet[k];
    const double top = k * (panel_top + panel_height + panel_bottom) + panel_top;
    double lo = 0.0, hi = 0.0;
    bool first = true;
    for (const auto* v : {f.source, f.baked})
      for (float x : *v) {
        if (!std::isfinite(x)) continue;
        lo = first ? x * scale : std::min(lo, x * scale);
        hi = first ? x * scale : std::max(hi, x * scale);
        first = false;
      }
    if (hi - lo < 1e-6) lo -= 0.5, hi += 0.5;
    const double pad = 0.05 * (hi - lo);
    lo -= pad, hi += pad;
    auto y_of = [&](double v) {
      return top + panel_height - (v * scale - lo) / (hi - lo) * panel_height;
    };
    s += "<g class=\"panel\" data-foot=\"" + escape(f.name) + "\">\n";
    s += "<text class=\"panel-title\" x=\"" + num(left) + "\" y=\"" + num(top - 8) + "\">" +
         escape(f.name) + "</text>\n";
    for (const auto& [a, b] : f.contacts)
      s += "<rect class=\"contact\" x=\"" + num(x_of(times[a])) + "\" y=\"" + num(top) +
           "\" width=\"" + num(std::max(x_of(times[b]) - x_of(times[a]), 1.0)) + "\" height=\"" +
           num(panel_height) + "\"/>\n";
    s += "<rect class=\"frame\" x=\"" + num(left) + "\" y=\"" + num(top) + "\" width=\"" + num(w) +
         "\" height=\"" + num(panel_height) + "\"/>\n";
    const std::vector<double> yt = ticks(lo, hi);
    const double ystep = yt.size() > 1 ? yt[1] - yt[0] : hi - lo;
    for (double v : yt) {
      const double y = top + panel_height - (v - lo) / (hi - lo) * panel_height;
      s += "<line class=\"grid\" x1=\"" + num(left) + "\" y1=\"" + num(y) + "\" x2=\"" +
           num(left + w) + "\" y2=\"" + num(y) + "\"/><text class=\"tick\" x=\"" + num(left - 4) +
           "\" y=\"" + num(y + 4) + "\" text-anchor=\"end\">" + tick_label(v, ystep) + "</text>\n";
    }
    const std::vector<double> xt = ticks(t0, t1);
    const double xstep = xt.size() > 1 ? xt[1] - xt[0] : t1 - t0;
    for (double t : xt)
      s += "<text class=\"tick\" x=\"" + num(x_of(t)) + "\" y=\"" + num(top + panel_height + 14) +
           "\" text-anchor=\"middle\">" + tick_label(t, xstep) + "</text>\n";
    s += "<text class=\"axis\" x=\"" + num(left + w + 6) + "\" y=\"" +
         num(top + panel_height + 14) + "\">s</text>\n";
    s += "<text class=\"axis\" x=\"" + num(left - 4) + "\" y=\"" + num(top - 8) +
         "\" text-anchor=\"end\">" + escape(units) + "</text>\n";
    for (const auto& [cls, v] : {std::pair{"source", f.source}, std::pair{"baked", f.baked}}) {
      s += std::string("<polyline class=\"") + cls + "\" points=\"";
      for (std::size_t i = 0; i < times.size(); ++i) {
        const double value = std::isfinite((*v)[i]) ? (*v)[i] : 0.0;
        s += (i ? " " : "") + num(x_of(times[i])) + "," + num(y_of(value));
      }
      s += "\"/>\n";
    }
    s += "</g>\n";
  }
  s += "</svg>\n";
  return s;
}

std::string skate_chart(const std::string& id, const QualityReport& q, const Skeleton& skeleton,
                        const ReportUnits& units) {
  const std::size_t n = std::min(q.source.contacts.size(), q.baked.contacts.size());
  const double top = 16.0, h = 160.0, bottom = 44.0;
  const double height = top + h + bottom;
  std::string s = "<h3>Skate per contact</h3>\n<svg id=\"" + id + "\" class=\"plot\" width=\"" +
                  num(plot_width) + "\" height=\"" + num(height) + "\" viewBox=\"0 0 " +
                  num(plot_width) + " " + num(height) + "\" role=\"img\">\n";
  double hi = 0.0;
  for (std::size_t i = 0; i < n; ++i)
    hi = std::max({hi, double(q.source.contacts[i].skate), double(q.baked.contacts[i].skate)});
  hi = std::max(hi * units.table_scale * 1.1, 1.0);
  const double w = plot_width - left - right;
  s += "<rect class=\"frame\" x=\"" + num(left) + "\" y=\"" + num(top) + "\" width=\"" + num(w) +
       "\" height=\"" + num(h) + "\"/>\n";
  const std::vector<double> yt = ticks(0.0, hi);
  const double ystep = yt.size() > 1 ? yt[1] - yt[0] : hi;
  for (double v : yt) {
    const double y = top + h - v / hi * h;
    s += "<line class=\"grid\" x1=\"" + num(left) + "\" y1=\"" + num(y) + "\" x2=\"" +
         num(left + w) + "\" y2=\"" + num(y) + "\"/><text class=\"tick\" x=\"" + num(left - 4) +
         "\" y=\"" + num(y + 4) + "\" text-anchor=\"end\">" + tick_label(v, ystep) + "</text>\n";
  }
  s += "<text class=\"axis\" x=\"" + num(left - 4) + "\" y=\"" + num(top - 4) +
       "\" text-anchor=\"end\">" + units.length + "</text>\n";
  if (n == 0)
    s += "<text class=\"note\" x=\"" + num(left + 10) + "\" y=\"" + num(top + h / 2) +
         "\">no contacts</text>\n";
  const double slot = w / std::max<std::size_t>(n, 1);
  const double bar = std::min(slot * 0.35, 40.0);
  for (std::size_t i = 0; i < n; ++i) {
    const ContactMetrics& a = q.source.contacts[i];
    const ContactMetrics& b = q.baked.contacts[i];
    const double cx = left + slot * (i + 0.5);
    const std::string foot = escape(skeleton.names[q.feet[a.foot].ankle]);
    s += "<g class=\"contact-bars\" data-foot=\"" + foot + "\">\n";
    for (const auto& [cls, v, x] :
         {std::tuple{"source", a.skate, cx - bar}, std::tuple{"baked", b.skate, cx}}) {
      const double bh = v * units.table_scale / hi * h;
      s += std::string("<rect class=\"bar ") + cls + "\" x=\"" + num(x) + "\" y=\"" +
           num(top + h - bh) + "\" width=\"" + num(bar) + "\" height=\"" + num(bh) + "\"><title>" +
           cls + ": " + fmt(units.metres ? "%.2f" : "%.3f", v * units.table_scale) + " " +
           units.length + "</title></rect>\n";
    }
    s += "<text class=\"tick\" x=\"" + num(cx) + "\" y=\"" + num(top + h + 14) +
         "\" text-anchor=\"middle\">" + foot + "</text><text class=\"tick\" x=\"" + num(cx) +
         "\" y=\"" + num(top + h + 28) + "\" text-anchor=\"middle\">" + std::to_string(a.first) +
         "&#8211;" + std::to_string(a.last) + "</text>\n</g>\n";
  }
  s += "</svg>\n";
  return s;
}

bool planted(const QualityReport& q, int foot, int frame) {
  for (const DetectedContact& c : q.contacts) {
    if (c.foot != foot) continue;
    if (c.last >= c.first ? (frame >= c.first && frame <= c.last)
                          : (frame >= c.first || frame <= c.last))
      return true;
  }
  return false;
}

// Side view: the horizontal axis is the direction of travel (the ground velocity, else the root's
// displacement, else +Z), the vertical the ground's normal; each cell is centred on the source.
std::string filmstrip(const std::string& id, const HtmlClip& clip, const Skeleton& skeleton) {
  const QualityReport& q = *clip.quality;
  const int joints = skeleton.joint_count();
  const int frames = static_cast<int>(clip.times.size());
  const Vec3 up = q.source_ground.normal.normalized();
  auto horizontal = [&](const Vec3& v) { return Vec3(v - up * up.dot(v)); };
  std::vector<Mat4> model(joints);
  auto positions = [&](std::span<const Transform> all, int f) {
    local_to_model(skeleton, all.subspan(std::size_t(f) * joints, joints), model);
    std::vector<Vec3> p(joints);
    for (int j = 0; j < joints; ++j) p[j] = model[j].block<3, 1>(0, 3);
    return p;
  };
  const std::vector<Vec3> first = positions(clip.source_frames, 0);
  const std::vector<Vec3> last = positions(clip.source_frames, frames - 1);
  Vec3 axis = horizontal(q.source_ground.velocity);
  if (axis.norm() < 1e-3f) axis = horizontal(last[0] - first[0]);
  if (axis.norm() < 1e-3f) axis = horizontal(Vec3::UnitZ());
  if (axis.norm() < 1e-3f) axis = horizontal(Vec3::UnitX());
  axis.normalize();

  const int cells = std::min(frames, 10);
  std::vector<int> picked;
  for (int i = 0; i < cells; ++i)
    picked.push_back(cells == 1 ? 0 : int(std::lround(double(i) * (frames - 1) / (cells - 1))));
  std::vector<std::vector<Vec3>> source, baked;
  double top = 0.0, width = 0.0;
  for (int f : picked) {
    source.push_back(positions(clip.source_frames, f));
    baked.push_back(positions(clip.baked_frames, f));
    double lo = 1e30, hi = -1e30;
    for (const auto* pose : {&source.back(), &baked.back()})
      for (const Vec3& p : *pose) {
        top = std::max(top, double(up.dot(p) - q.source_ground.height));
        lo = std::min(lo, double(axis.dot(p))), hi = std::max(hi, double(axis.dot(p)));
      }
    width = std::max(width, hi - lo);
  }
  const double cell_w = plot_width / cells, cell_h = 190.0, margin = 12.0;
  const double model_size = std::max({top, width, 1e-3});
  const double scale =
      std::min((cell_h - 2 * margin) / model_size, (cell_w - 4.0) / std::max(width * 1.2, 1e-3));
  const double ground_y = cell_h - margin;
  std::string s = "<h3>Side view, source (grey) against baked</h3>\n<svg id=\"" + id +
                  "\" class=\"filmstrip\" width=\"" + num(plot_width) + "\" height=\"" +
                  num(cell_h + 16) + "\" viewBox=\"0 0 " + num(plot_width) + " " +
                  num(cell_h + 16) + "\" role=\"img\">\n";
  for (int i = 0; i < cells; ++i) {
    double centre = 0.0;
    for (const Vec3& p : source[i]) centre += axis.dot(p);
    centre /= joints;
    const double cx = cell_w * (i + 0.5);
    s += "<g class=\"cell\" data-frame=\"" + std::to_string(picked[i]) + "\">\n";
    s += "<line class=\"ground\" x1=\"" + num(cell_w * i + 2) + "\" y1=\"" + num(ground_y) +
         "\" x2=\"" + num(cell_w * (i + 1) - 2) + "\" y2=\"" + num(ground_y) + "\"/>\n";
    for (const auto& [cls, pose] :
         {std::pair{"source", &source[i]}, std::pair{"baked", &baked[i]}}) {
      auto x = [&](const Vec3& p) { return cx + (axis.dot(p) - centre) * scale; };
      auto y = [&](const Vec3& p) {
        return ground_y - (up.dot(p) - q.source_ground.height) * scale;
      };
      s += std::string("<path class=\"stick ") + cls + "\" d=\"";
      bool any = false;
      for (int j = 0; j < joints; ++j) {
        const int parent = skeleton.parents[j];
        // A bone from a skeleton root (the root on the ground under the hips) is not a limb.
        if (parent < 0 || skeleton.parents[parent] < 0) continue;
        s += std::string(any ? " " : "") + "M" + num(x((*pose)[parent])) + " " +
             num(y((*pose)[parent])) + "L" + num(x((*pose)[j])) + " " + num(y((*pose)[j]));
        any = true;
      }
      s += "\"/>\n";
      if (std::string(cls) == "baked")
        for (std::size_t k = 0; k < q.feet.size(); ++k)
          if (planted(q, int(k), picked[i]))
            s += "<circle class=\"planted\" cx=\"" + num(x((*pose)[q.feet[k].ankle])) + "\" cy=\"" +
                 num(y((*pose)[q.feet[k].ankle])) + "\" r=\"3\"/>\n";
    }
    s += "<text class=\"tick\" x=\"" + num(cx) + "\" y=\"" + num(cell_h + 10) +
         "\" text-anchor=\"middle\">frame " + std::to_string(picked[i]) + "</text>\n</g>\n";
  }
  s += "</svg>\n";
  return s;
}

std::string metrics_table(const QualityReport& q, const Skeleton& skeleton, const ReportUnits& u) {
  std::string s =
      "<table class=\"metrics\"><tr><th>metric</th><th>source</th><th>baked</th></tr>\n";
  for (const MetricInfo& m : metric_list()) {
    const double a = *metric_value(q.source, m.name), b = *metric_value(q.baked, m.name);
    const std::string units = m.units;
    auto show = [&](double v) {
      if (units == "m") return fmt(u.metres ? "%.2f " : "%.3f ", v * u.table_scale) + u.length;
      if (units == "rad") return fmt("%.2f&#176;", v * 180.0 / 3.14159265358979323846);
      if (units == "rad/s^2") return fmt("%.1f rad/s&#178;", v);
      if (std::string(m.name) == "contacts") return fmt("%.0f", v);
      if (std::string(m.name) == "max_bone_length_change") return fmt("%.3f %%", v * 100.0);
      return fmt("%.3f", v);
    };
    s += "<tr><td>" + escape(m.label) + "</td><td>" + show(a) + "</td><td>" + show(b) +
         "</td></tr>\n";
  }
  s += "</table>\n";
  std::string feet;
  for (const ReportFoot& f : q.feet) feet += (feet.empty() ? "" : ", ") + skeleton.names[f.ankle];
  s += "<p class=\"note\">Feet " + escape(feet.empty() ? std::string("none") : feet) + " (" +
       escape(q.feet_from) + "); contacts " + escape(q.contacts_from) + "; ground speed " +
       fmt("%.3f", u.metres_per_unit * q.source_ground.velocity.norm()) + " " + u.speed +
       " in the source, " + fmt("%.3f", u.metres_per_unit * q.baked_ground.velocity.norm()) + " " +
       u.speed + " baked (" + escape(q.velocity_from) +
       "). Heights and speeds are of the contact point (the ankle) in the ground frame; float is " +
       "measured above the ankle's lowest height in the source.</p>\n";
  return s;
}

constexpr const char* style = R"(<style>
body { font: 14px sans-serif; margin: 24px; color: #222; }
h1 { font-size: 20px; } h2 { font-size: 17px; margin-top: 32px; } h3 { font-size: 14px; margin: 18px 0 4px; }
table.metrics { border-collapse: collapse; } table.metrics td, table.metrics th { padding: 2px 12px; border-bottom: 1px solid #ddd; text-align: right; }
table.metrics td:first-child, table.metrics th:first-child { text-align: left; }
svg text { font: 11px sans-serif; fill: #444; }
.frame { fill: none; stroke: #999; } .grid { stroke: #eee; }
.contact { fill: #cde6c7; }
polyline { fill: none; stroke-width: 1.5; }
polyline.source, .stick.source { stroke: #999; } polyline.source { stroke-dasharray: 5 3; }
polyline.baked, .stick.baked { stroke: #c0392b; }
.stick { fill: none; stroke-width: 2; stroke-linecap: round; } .stick.source { stroke-width: 3; opacity: 0.6; }
.bar.source { fill: #aaa; } .bar.baked { fill: #c0392b; }
.ground { stroke: #6a8; stroke-width: 2; } .planted { fill: #2a7; }
.legend span { display: inline-block; margin-right: 16px; }
</style>
)";

}  // namespace

std::string html_report(const std::string& title, const Skeleton& skeleton,
                        std::span<const HtmlClip> clips, const ReportUnits& units) {
  std::string s =
      "<!DOCTYPE html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\">\n<title>" +
      escape(title) + "</title>\n" + style + "</head>\n<body>\n<h1>" + escape(title) +
      "</h1>\n<p class=\"legend\"><span style=\"color:#999\">&#9472; &#9472; source</span>"
      "<span style=\"color:#c0392b\">&#9472;&#9472; baked</span>"
      "<span style=\"background:#cde6c7\">&#160;contact&#160;</span></p>\n";
  for (std::size_t i = 0; i < clips.size(); ++i) {
    const HtmlClip& c = clips[i];
    const QualityReport& q = *c.quality;
    const std::string suffix = i == 0 ? "" : "-" + std::to_string(i);
    const int frames = static_cast<int>(c.times.size());
    s += "<section class=\"clip\" id=\"clip" + suffix + "\">\n<h2>" + escape(c.source_name) +
         " &#8594; " + escape(c.baked_name) + " (" + std::to_string(frames) + " frames)</h2>\n";
    s += metrics_table(q, skeleton, units);
    std::vector<Series> height, speed;
    for (std::size_t k = 0; k < q.feet.size(); ++k) {
      std::vector<std::pair<int, int>> contacts;
      for (const DetectedContact& d : q.contacts)
        if (d.foot == int(k))
          for (const auto& r : ranges(d.first, d.last, frames)) contacts.push_back(r);
      const std::string name = skeleton.names[q.feet[k].ankle];
      height.push_back(
          Series{name, &q.series[k].source_height, &q.series[k].baked_height, contacts});
      speed.push_back(Series{name, &q.series[k].source_speed, &q.series[k].baked_speed, contacts});
    }
    s += line_plot("foot-height" + suffix, "Foot height above the ground",
                   units.metres ? "cm" : "units",
                   units.metres ? 100.0 * units.metres_per_unit : 1.0, c.times, height);
    s += line_plot("foot-speed" + suffix, "Foot horizontal speed in the ground frame", units.speed,
                   units.metres_per_unit, c.times, speed);
    s += skate_chart("skate-per-contact" + suffix, q, skeleton, units);
    s += filmstrip("filmstrip" + suffix, c, skeleton);
    s += "</section>\n";
  }
  s += "</body>\n</html>\n";
  return s;
}

}  // namespace ikg::cli
