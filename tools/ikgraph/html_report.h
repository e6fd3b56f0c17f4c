// The bake's HTML report (`ikgraph bake --html`): one self-contained page, inline SVG only (no
// scripts, no network), the same bytes for the same bake.
//
// Per clip: the before/after metrics table; plots of each foot's contact-point height and
// horizontal ground-frame speed over time, source against baked, contact intervals shaded; skate
// per contact; a side-view stick-figure filmstrip of the source against the baked clip. The SVG
// elements have stable ids for scripts and tests: "foot-height", "foot-speed",
// "skate-per-contact", "filmstrip" (the first clip; the clip at index k > 0 adds "-k").
#pragma once

#include <span>
#include <string>

#include "quality_report.h"

namespace ikg::cli {

struct HtmlClip {
  std::string source_name;
  std::string baked_name;
  std::span<const float> times;
  std::span<const Transform> source_frames;  // frame-major, times.size() × joints
  std::span<const Transform> baked_frames;
  const QualityReport* quality = nullptr;
};

// Lengths and speeds as `units` shows them (report_units()).
std::string html_report(const std::string& title, const Skeleton& skeleton,
                        std::span<const HtmlClip> clips, const ReportUnits& units);

}  // namespace ikg::cli
