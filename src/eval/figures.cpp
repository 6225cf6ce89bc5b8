#include "src/eval/figures.h"

#include <cairo-svg.h>
#include <cairo.h>

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <functional>
#include <iterator>
#include <map>
#include <sstream>

#include "src/core/atomic_output.h"
#include "src/core/csv.h"
#include "src/core/error.h"
#include "src/core/input_file.h"

namespace posetalk {
namespace {

namespace fs = std::filesystem;

// --- the CSVs ----------------------------------------------------------------

// A CSV with a header row; cells looked up by column name, errors naming
// the file, the line and the column.
class Table {
 public:
  explicit Table(const std::string& path) : path_(path) {
    requireRegularFile(path, "CSV file");
    std::ifstream f(path);
    if (!f) fail("{}: cannot be read", path);
    std::string line;
    if (!std::getline(f, line)) fail("{}: is empty, expected a CSV with a header row", path);
    header_ = splitCsvLine(line);
    for (size_t n = 2; std::getline(f, line); ++n) {
      if (trimCsvCell(line).empty()) continue;
      rows_.push_back(splitCsvLine(line));
      lines_.push_back(n);
    }
  }
  size_t size() const { return rows_.size(); }  // 0 for a table eval left empty (e.g. no face models)
  size_t line(size_t row) const { return lines_[row]; }
  const std::string& path() const { return path_; }
  const std::string& text(size_t row, const std::string& name) const {
    const size_t c = column(name);
    if (c >= rows_[row].size()) fail("{}:{}: missing the {} value", path_, lines_[row], name);
    return rows_[row][c];
  }
  double number(size_t row, const std::string& name) const {
    const std::string& cell = text(row, name);
    double v = 0;
    if (!parseCsvNumber(cell, v)) {
      fail("{}:{}: {} is \"{}\", expected a number", path_, lines_[row], name, printableCell(cell));
    }
    return v;
  }

 private:
  size_t column(const std::string& name) const {
    const auto it = std::find(header_.begin(), header_.end(), name);
    if (it == header_.end()) fail("{}: no {} column", path_, name);
    return size_t(it - header_.begin());
  }
  std::string path_;
  std::vector<std::string> header_;
  std::vector<std::vector<std::string>> rows_;
  std::vector<size_t> lines_;
};

// --- drawing ---------------------------------------------------------------------

using Colour = std::array<double, 3>;

// cairo numbers an SVG's surfaces ("surface7") by a counter of the whole
// process, so a figure's bytes would depend on the figures drawn before it:
// number them from 1 in each file instead.
void renumberSurfaces(const std::string& path, const std::string& target) {
  std::string svg;
  {
    std::ifstream f(path, std::ios::binary);
    svg.assign(std::istreambuf_iterator<char>(f), {});
  }
  static const std::string kWord = "surface";
  std::map<std::string, std::string> renamed;
  std::string out;
  size_t at = 0;
  for (size_t hit; (hit = svg.find(kWord, at)) != std::string::npos;) {
    size_t end = hit + kWord.size();
    while (end < svg.size() && std::isdigit(static_cast<unsigned char>(svg[end]))) ++end;
    out.append(svg, at, end - at);
    if (end > hit + kWord.size()) {
      const std::string number = svg.substr(hit + kWord.size(), end - hit - kWord.size());
      const auto it = renamed.emplace(number, std::to_string(renamed.size() + 1)).first;
      out.resize(out.size() - number.size());
      out += it->second;
    }
    at = end;
  }
  out.append(svg, at, std::string::npos);
  std::ofstream f(path, std::ios::binary | std::ios::trunc);
  f << out;
  if (!f.flush()) fail("{}: cannot write the figure", target);
}

// A cairo surface that becomes `path` (through a temporary file) when done.
class Canvas {
 public:
  Canvas(const std::string& path, const std::string& format, double width, double height, double scale)
      : out_(path, "--out"), png_(format == "png") {
    surface_ = png_ ? cairo_image_surface_create(CAIRO_FORMAT_RGB24, int(std::lround(width * scale)),
                                                 int(std::lround(height * scale)))
                    : cairo_svg_surface_create(out_.temp().c_str(), width, height);
    cr_ = cairo_create(surface_);
    if (png_) cairo_scale(cr_, scale, scale);
    cairo_set_source_rgb(cr_, 1, 1, 1);
    cairo_paint(cr_);
    // Text rendered the same whatever the user's fontconfig says about hinting and antialiasing.
    cairo_font_options_t* fonts = cairo_font_options_create();
    cairo_font_options_set_antialias(fonts, CAIRO_ANTIALIAS_GRAY);
    cairo_font_options_set_hint_style(fonts, CAIRO_HINT_STYLE_NONE);
    cairo_font_options_set_hint_metrics(fonts, CAIRO_HINT_METRICS_OFF);
    cairo_set_font_options(cr_, fonts);
    cairo_font_options_destroy(fonts);
  }
  ~Canvas() {
    cairo_destroy(cr_);
    cairo_surface_destroy(surface_);
  }
  Canvas(const Canvas&) = delete;
  Canvas& operator=(const Canvas&) = delete;
  cairo_t* cr() { return cr_; }

  void commit() {
    cairo_status_t status = cairo_status(cr_);
    if (png_ && status == CAIRO_STATUS_SUCCESS) status = cairo_surface_write_to_png(surface_, out_.temp().c_str());
    cairo_surface_finish(surface_);
    if (status == CAIRO_STATUS_SUCCESS) status = cairo_surface_status(surface_);
    if (status != CAIRO_STATUS_SUCCESS) fail("{}: cannot write the figure: {}", out_.target(), cairo_status_to_string(status));
    if (!png_) renumberSurfaces(out_.temp(), out_.target());
    out_.commit();
  }

 private:
  AtomicOutput out_;
  bool png_;
  cairo_surface_t* surface_ = nullptr;
  cairo_t* cr_ = nullptr;
};

enum class Align { Left, Centre, Right };

void text(cairo_t* cr, const std::string& s, double x, double y, Align align, double size, bool bold = false) {
  cairo_select_font_face(cr, "DejaVu Sans", CAIRO_FONT_SLANT_NORMAL,
                         bold ? CAIRO_FONT_WEIGHT_BOLD : CAIRO_FONT_WEIGHT_NORMAL);
  cairo_set_font_size(cr, size);
  cairo_text_extents_t e;
  cairo_text_extents(cr, s.c_str(), &e);
  const double dx = align == Align::Left ? 0 : align == Align::Centre ? e.x_advance / 2 : e.x_advance;
  cairo_move_to(cr, x - dx, y);
  cairo_show_text(cr, s.c_str());
}

double textWidth(cairo_t* cr, const std::string& s, double size) {
  cairo_set_font_size(cr, size);
  cairo_text_extents_t e;
  cairo_text_extents(cr, s.c_str(), &e);
  return e.x_advance;
}

// Words packed into lines no wider than `width`.
std::vector<std::string> wrap(cairo_t* cr, const std::string& s, double width, double size) {
  std::vector<std::string> lines;
  std::stringstream ss(s);
  for (std::string word; ss >> word;) {
    if (!lines.empty() && textWidth(cr, lines.back() + " " + word, size) <= width) {
      lines.back() += " " + word;
    } else {
      lines.push_back(word);
    }
  }
  return lines;
}

void setColour(cairo_t* cr, const Colour& c) { cairo_set_source_rgb(cr, c[0], c[1], c[2]); }

// An axis from lo to hi with ticks at round numbers (1, 2 or 5 times a power of ten).
struct Axis {
  double lo = 0, hi = 1, step = 0.2;
  int decimals = 1;
  Axis(double a, double b, bool fromZero) {
    if (fromZero) a = std::min(a, 0.0), b = std::max(b, 0.0);
    if (fromZero && a == 0 && b == 0) b = 1;  // all zero: a 0-1 axis
    // A constant: widen by a little, relative to the value so that large values widen too.
    if (!(b - a > 1e-9 * std::max(std::abs(a), std::abs(b)))) {
      const double pad = std::max(0.5, 1e-3 * std::abs(a));
      a -= pad, b += pad;
    }
    const double raw = (b - a) / 5, mag = std::pow(10.0, std::floor(std::log10(raw))), f = raw / mag;
    step = (f < 1.5 ? 1 : f < 3 ? 2 : f < 7 ? 5 : 10) * mag;
    lo = std::floor(a / step) * step, hi = std::ceil(b / step) * step;
    decimals = std::min(6, std::max(0, int(-std::floor(std::log10(step) + 1e-9))));
  }
  double map(double v, double top, double bottom) const { return bottom - (v - lo) / (hi - lo) * (bottom - top); }
  std::vector<double> ticks() const {
    std::vector<double> t;
    for (long k = std::lround(lo / step); double(k) * step <= hi + step * 1e-6; ++k) t.push_back(double(k) * step);
    return t;
  }
  std::string label(double v) const { return fmt::format("{:.{}f}", std::abs(v) < step * 1e-6 ? 0.0 : v, decimals); }
};

// Horizontal grid lines and their labels at the left of the plot area.
void drawYAxis(cairo_t* cr, const Axis& axis, double left, double right, double top, double bottom) {
  cairo_set_line_width(cr, 0.5);
  for (double v : axis.ticks()) {
    const double y = axis.map(v, top, bottom);
    cairo_set_source_rgb(cr, 0.85, 0.85, 0.85);
    cairo_move_to(cr, left, y);
    cairo_line_to(cr, right, y);
    cairo_stroke(cr);
    cairo_set_source_rgb(cr, 0.3, 0.3, 0.3);
    text(cr, axis.label(v), left - 4, y + 3, Align::Right, 8);
  }
  cairo_set_source_rgb(cr, 0.3, 0.3, 0.3);
  cairo_set_line_width(cr, 0.8);
  cairo_move_to(cr, left, top);
  cairo_line_to(cr, left, bottom);
  cairo_line_to(cr, right, bottom);
  cairo_stroke(cr);
}

struct BarPanel {
  std::string title;
  std::vector<std::string> methods;
  std::vector<double> values;
  int decimals = 3;
};

constexpr double kBarPanelWidth = 300, kBarPanelHeight = 280;

void drawBars(cairo_t* cr, const BarPanel& p, double x0, double y0) {
  const double left = x0 + 48, right = x0 + kBarPanelWidth - 12, top = y0 + 36, bottom = y0 + kBarPanelHeight - 44;
  setColour(cr, {0, 0, 0});
  text(cr, p.title, x0 + kBarPanelWidth / 2, y0 + 18, Align::Centre, 11, true);
  const auto [lo, hi] = std::minmax_element(p.values.begin(), p.values.end());
  const Axis axis(*lo, *hi, true);
  drawYAxis(cr, axis, left, right, top, bottom);
  const double slot = (right - left) / double(p.values.size()), zero = axis.map(0, top, bottom);
  for (size_t i = 0; i < p.values.size(); ++i) {
    const double cx = left + slot * (double(i) + 0.5), y = axis.map(p.values[i], top, bottom);
    setColour(cr, methodColour(p.methods[i]));
    cairo_rectangle(cr, cx - slot * 0.32, std::min(y, zero), slot * 0.64, std::abs(zero - y));
    cairo_fill(cr);
    cairo_set_source_rgb(cr, 0.15, 0.15, 0.15);
    text(cr, fmt::format("{:.{}f}", p.values[i], p.decimals), cx, p.values[i] >= 0 ? y - 3 : y + 10, Align::Centre, 8);
    double ly = bottom + 12;
    for (const std::string& line : wrap(cr, p.methods[i], slot - 2, 8)) {
      text(cr, line, cx, ly, Align::Centre, 8);
      ly += 10;
    }
  }
}

// One figure of bar panels side by side, one bar per table row.
void barFigure(const std::string& path, const FigureOptions& o, const std::vector<BarPanel>& panels) {
  Canvas canvas(path, o.format, kBarPanelWidth * double(panels.size()), kBarPanelHeight, o.scale);
  for (size_t i = 0; i < panels.size(); ++i) drawBars(canvas.cr(), panels[i], kBarPanelWidth * double(i), 0);
  canvas.commit();
}

std::vector<BarPanel> barPanels(const Table& t, const std::vector<std::pair<std::string, std::string>>& columns,
                                const std::vector<int>& decimals) {
  std::vector<BarPanel> panels;
  for (size_t c = 0; c < columns.size(); ++c) {
    BarPanel p;
    p.title = columns[c].second;
    p.decimals = decimals[c];
    for (size_t r = 0; r < t.size(); ++r) {
      p.methods.push_back(t.text(r, "method"));
      p.values.push_back(t.number(r, columns[c].first));
    }
    panels.push_back(p);
  }
  return panels;
}

// Bars grouped by measure (pitch, yaw, ...), a bar per method in each
// group, a dashed line at `reference` (the right value), a legend below.
struct GroupedPanel {
  std::string title;
  std::vector<std::string> groups, methods;
  std::vector<std::vector<double>> values;  // [method][group]
  double reference = 1;
  int decimals = 2;
};

constexpr double kGroupedPanelWidth = 600;

void drawGroupedBars(cairo_t* cr, const GroupedPanel& p, double x0, double y0) {
  const double left = x0 + 48, right = x0 + kGroupedPanelWidth - 12, top = y0 + 36, bottom = y0 + kBarPanelHeight - 58;
  setColour(cr, {0, 0, 0});
  text(cr, p.title, x0 + kGroupedPanelWidth / 2, y0 + 18, Align::Centre, 11, true);
  double lo = p.reference, hi = p.reference;
  for (const auto& row : p.values) {
    for (double v : row) lo = std::min(lo, v), hi = std::max(hi, v);
  }
  const Axis axis(lo, hi, true);
  drawYAxis(cr, axis, left, right, top, bottom);
  const double slot = (right - left) / double(p.groups.size()), zero = axis.map(0, top, bottom);
  const double bar = slot * 0.8 / double(std::max<size_t>(p.methods.size(), 1));
  for (size_t g = 0; g < p.groups.size(); ++g) {
    const double start = left + slot * double(g) + slot * 0.1;
    for (size_t m = 0; m < p.methods.size(); ++m) {
      const double v = p.values[m][g], x = start + bar * double(m), y = axis.map(v, top, bottom);
      setColour(cr, methodColour(p.methods[m]));
      cairo_rectangle(cr, x + bar * 0.08, std::min(y, zero), bar * 0.84, std::abs(zero - y));
      cairo_fill(cr);
      cairo_set_source_rgb(cr, 0.15, 0.15, 0.15);
      text(cr, fmt::format("{:.{}f}", v, p.decimals), x + bar / 2, v >= 0 ? y - 3 : y + 10, Align::Centre, 7);
    }
    cairo_set_source_rgb(cr, 0.15, 0.15, 0.15);
    text(cr, p.groups[g], left + slot * (double(g) + 0.5), bottom + 12, Align::Centre, 9);
  }
  // The right value, over the bars.
  const double ry = axis.map(p.reference, top, bottom);
  const double dash[] = {4, 3};
  cairo_set_dash(cr, dash, 2, 0);
  cairo_set_source_rgb(cr, 0.4, 0.4, 0.4);
  cairo_set_line_width(cr, 1.0);
  cairo_move_to(cr, left, ry);
  cairo_line_to(cr, right, ry);
  cairo_stroke(cr);
  cairo_set_dash(cr, nullptr, 0, 0);
  double lx = left;
  for (const std::string& m : p.methods) {
    setColour(cr, methodColour(m));
    cairo_rectangle(cr, lx, bottom + 24, 9, 9);
    cairo_fill(cr);
    cairo_set_source_rgb(cr, 0.15, 0.15, 0.15);
    text(cr, m, lx + 12, bottom + 32, Align::Left, 8);
    lx += 24 + textWidth(cr, m, 8);
  }
}

// Table 5: the amplitude ratios (grouped) and, where eval had them, the
// Fréchet distance and Beat Align, of the "all" rows (every speaker pooled).
void realismFigure(const std::string& path, const FigureOptions& o, const GroupedPanel& amplitude,
                   const std::vector<BarPanel>& panels) {
  Canvas canvas(path, o.format, kGroupedPanelWidth + kBarPanelWidth * double(panels.size()), kBarPanelHeight, o.scale);
  drawGroupedBars(canvas.cr(), amplitude, 0, 0);
  for (size_t i = 0; i < panels.size(); ++i) {
    drawBars(canvas.cr(), panels[i], kGroupedPanelWidth + kBarPanelWidth * double(i), 0);
  }
  canvas.commit();
}

struct Series {
  std::string method;
  std::vector<double> pitch, yaw, roll;  // degrees
};

// Pitch, yaw and roll over one window, stacked, every method's line in each.
void poseFigure(const std::string& path, const FigureOptions& o, const std::string& speaker,
                const std::vector<Series>& series) {
  constexpr double width = 720, legend = 46, panel = 170;
  Canvas canvas(path, o.format, width, legend + 3 * panel + 24, o.scale);
  cairo_t* cr = canvas.cr();
  setColour(cr, {0, 0, 0});
  text(cr, speaker + ": head pose over the first test window, the real motion and every method's", 12, 18,
       Align::Left, 11, true);
  double lx = 56;
  for (const Series& s : series) {
    setColour(cr, methodColour(s.method));
    cairo_set_line_width(cr, s.method == "Real" ? 2.0 : 1.4);
    cairo_move_to(cr, lx, 34);
    cairo_line_to(cr, lx + 18, 34);
    cairo_stroke(cr);
    cairo_set_source_rgb(cr, 0.15, 0.15, 0.15);
    text(cr, s.method, lx + 22, 37, Align::Left, 9);
    lx += 34 + textWidth(cr, s.method, 9);
  }
  size_t frames = 0;
  for (const Series& s : series) frames = std::max(frames, s.pitch.size());
  const char* names[3] = {"pitch (degrees)", "yaw (degrees)", "roll (degrees)"};
  for (int k = 0; k < 3; ++k) {
    auto values = [k](const Series& s) -> const std::vector<double>& { return k == 0 ? s.pitch : k == 1 ? s.yaw : s.roll; };
    double lo = 1e300, hi = -1e300;
    for (const Series& s : series) {
      for (double v : values(s)) lo = std::min(lo, v), hi = std::max(hi, v);
    }
    const double top = legend + panel * k + 8, bottom = legend + panel * (k + 1) - 14, left = 56, right = width - 16;
    const Axis axis(lo, hi, false);
    Axis time(0, double(std::max<size_t>(frames, 2) - 1), true);
    if (time.step < 1) time.step = 1, time.decimals = 0;  // whole frames
    drawYAxis(cr, axis, left, right, top, bottom);
    cairo_save(cr);
    cairo_translate(cr, 14, (top + bottom) / 2);
    cairo_rotate(cr, -M_PI / 2);
    text(cr, names[k], 0, 0, Align::Centre, 9);
    cairo_restore(cr);
    const double last = double(std::max<size_t>(frames, 2) - 1);  // the axis ends at the last frame
    for (double f : time.ticks()) {
      if (f > last + 1e-9) break;
      const double x = left + f / last * (right - left);
      text(cr, time.label(f), x, bottom + 10, Align::Centre, 8);
    }
    // The real motion last, on top.
    for (int pass = 0; pass < 2; ++pass) {
      for (const Series& s : series) {
        if ((s.method == "Real") != (pass == 1)) continue;
        const std::vector<double>& v = values(s);
        setColour(cr, methodColour(s.method));
        cairo_set_line_width(cr, s.method == "Real" ? 2.0 : 1.4);
        for (size_t i = 0; i < v.size(); ++i) {
          const double x = left + double(i) / last * (right - left), y = axis.map(v[i], top, bottom);
          i == 0 ? cairo_move_to(cr, x, y) : cairo_line_to(cr, x, y);
        }
        cairo_stroke(cr);
      }
    }
  }
  cairo_set_source_rgb(cr, 0.3, 0.3, 0.3);
  text(cr, "frame", width / 2, legend + 3 * panel + 14, Align::Centre, 9);
  canvas.commit();
}

// File names from speaker names: letters, digits, '-' and '_' kept.
std::string fileStem(const std::string& s) {
  std::string out = s;
  for (char& c : out) {
    if (!std::isalnum(static_cast<unsigned char>(c)) && c != '-' && c != '_') c = '_';
  }
  return out;
}

}  // namespace

std::array<double, 3> methodColour(const std::string& method) {
  static const std::map<std::string, Colour> known = {
      {"Real", {0.1, 0.1, 0.1}},          {"Mean", {0.6, 0.6, 0.6}},
      {"Random", {0.9, 0.6, 0.0}},        {"NN", {0.55, 0.35, 0.75}},
      {"CNN", {0.2, 0.6, 0.3}},           {"PoseGAN", {0.8, 0.1, 0.1}},
      {"Fixed identity", {0.6, 0.6, 0.6}}, {"PGFace", {0.8, 0.1, 0.1}},
      {"Identity (the rendering)", {0.6, 0.6, 0.6}}, {"Per-frame generator", {0.2, 0.4, 0.8}},
      {"Temporal generator", {0.8, 0.1, 0.1}},
  };
  if (const auto it = known.find(method); it != known.end()) return it->second;
  // Another method (a model of the user's): a colour from its name, the same every run.
  uint32_t h = 2166136261u;
  for (unsigned char c : method) h = (h ^ c) * 16777619u;
  return {0.2 + 0.6 * double(h & 255) / 255, 0.2 + 0.6 * double((h >> 8) & 255) / 255,
          0.2 + 0.6 * double((h >> 16) & 255) / 255};
}

std::vector<std::string> makeFigures(const FigureOptions& o) {
  if (o.format != "png" && o.format != "svg") failUsage("--format {}: expected png or svg", o.format);
  if (!(o.scale >= 0.25 && o.scale <= 8)) failUsage("--scale {}: expected a number from 0.25 to 8", o.scale);
  if (!fs::is_directory(o.input)) fail("{}: no such folder (expected the folder eval --out wrote)", o.input);
  const auto in = [&](const char* name) { return (fs::path(o.input) / name).string(); };
  const auto out = [&](const std::string& stem) { return (fs::path(o.output) / (stem + "." + o.format)).string(); };
  const char* inputs[] = {"table1.csv", "table2.csv", "table3.csv", "table4.csv", "table5.csv", "poses.csv", "vid2vid.csv"};
  if (std::none_of(std::begin(inputs), std::end(inputs), [&](const char* n) { return fs::exists(in(n)); })) {
    fail("{}: has none of table1-5.csv, poses.csv, vid2vid.csv (made by posetalk eval --out, eval vid2vid --out)",
         o.input);
  }
  // Every CSV is read (and checked) before the first figure is written.
  std::vector<std::pair<std::string, std::function<void()>>> jobs;
  auto bars = [&](const char* csv, const std::string& stem, std::vector<std::pair<std::string, std::string>> columns,
                  std::vector<int> decimals) {
    if (!fs::exists(in(csv))) return;
    const Table table(in(csv));
    if (table.size() == 0) return;  // a table eval had nothing for
    const std::vector<BarPanel> panels = barPanels(table, columns, decimals);
    jobs.push_back({out(stem), [&o, panels, path = out(stem)] { barFigure(path, o, panels); }});
  };
  bars("table1.csv", "table1", {{"accepted", "Table 1: windows the SVM accepts"}}, {3});
  bars("table2.csv", "table2", {{"L_pose", "Table 2: L_pose"}, {"L_p_motion", "Table 2: L_p-motion"}}, {3, 4});
  bars("table3.csv", "table3", {{"L_shape", "Table 3: L_shape (mm\u00b2)"}, {"L_s_motion", "Table 3: L_s-motion (mm\u00b2)"}},
       {3, 4});
  bars("table4.csv", "table4",
       {{"true_speaker_confidence", "Table 4: confidence in the speaker"}, {"named", "Table 4: windows named right"}},
       {3, 3});
  if (fs::exists(in("table5.csv"))) {
    const Table t(in("table5.csv"));
    GroupedPanel amplitude;
    amplitude.title = "Table 5: amplitude, generated / real (all speakers)";
    amplitude.groups = {"pitch", "yaw", "roll", "velocity"};
    BarPanel frechet, beats;
    frechet.title = "Table 5: Fr\u00e9chet motion distance", beats.title = "Table 5: Beat Align";
    frechet.decimals = 2;
    for (size_t r = 0; r < t.size(); ++r) {
      if (t.text(r, "speaker") != "all") continue;
      const std::string& method = t.text(r, "method");
      beats.methods.push_back(method);
      beats.values.push_back(t.number(r, "beat_align"));
      if (method == "Real") continue;  // 1 and 0 by definition
      amplitude.methods.push_back(method);
      amplitude.values.push_back({t.number(r, "amplitude_pitch"), t.number(r, "amplitude_yaw"),
                                  t.number(r, "amplitude_roll"), t.number(r, "velocity")});
      if (!t.text(r, "frechet").empty()) frechet.methods.push_back(method), frechet.values.push_back(t.number(r, "frechet"));
    }
    if (t.size() > 0 && beats.methods.empty()) fail("{}: no rows for speaker \"all\"", t.path());
    if (!amplitude.methods.empty()) {
      std::vector<BarPanel> panels;
      if (frechet.methods.size() == amplitude.methods.size()) panels.push_back(frechet);  // eval without a classifier has none
      panels.push_back(beats);
      jobs.push_back({out("table5"), [&o, amplitude, panels, path = out("table5")] { realismFigure(path, o, amplitude, panels); }});
    }
  }
  bars("vid2vid.csv", "vid2vid", {{"psnr_db", "vid2vid: PSNR (dB)"}, {"ssim", "vid2vid: SSIM"}, {"flicker", "vid2vid: flicker"}},
       {2, 4, 3});
  if (fs::exists(in("poses.csv"))) {
    const Table t(in("poses.csv"));
    // One series per (speaker, method), in the order they first appear; rows
    // may come in any order, each frame of a series exactly once.
    std::vector<std::string> speakers;
    std::map<std::string, std::vector<Series>> bySpeaker;
    std::map<std::pair<std::string, std::string>, std::map<long, std::array<double, 3>>> frames;
    for (size_t r = 0; r < t.size(); ++r) {
      const std::string& speaker = t.text(r, "speaker");
      const std::string& method = t.text(r, "method");
      if (speaker.empty() || method.empty()) fail("{}:{}: no speaker or no method", t.path(), t.line(r));
      const double f = t.number(r, "frame");
      if (f < 0 || f != std::floor(f)) fail("{}:{}: frame is {}, expected a frame number", t.path(), t.line(r), f);
      auto& series = frames[{speaker, method}];
      if (series.empty()) {
        if (!bySpeaker.count(speaker)) speakers.push_back(speaker);
        bySpeaker[speaker].push_back({method, {}, {}, {}});
      }
      constexpr double deg = 180.0 / M_PI;
      const std::array<double, 3> v = {t.number(r, "pose_Rx") * deg, t.number(r, "pose_Ry") * deg,
                                       t.number(r, "pose_Rz") * deg};
      if (!series.emplace(long(f), v).second) {
        fail("{}:{}: a second row for {}, {}, frame {}", t.path(), t.line(r), speaker, method, long(f));
      }
    }
    std::map<std::string, std::string> stems;  // file stem -> speaker
    for (const std::string& s : speakers) {
      for (Series& series : bySpeaker[s]) {
        const auto& rows = frames[{s, series.method}];
        if (rows.rbegin()->first + 1 != long(rows.size())) {
          fail("{}: {}, {} has {} rows for frames 0 to {}: frames are missing", t.path(), s, series.method,
               rows.size(), rows.rbegin()->first);
        }
        for (const auto& [frame, v] : rows) {
          series.pitch.push_back(v[0]), series.yaw.push_back(v[1]), series.roll.push_back(v[2]);
        }
      }
      const std::string stem = "poses-" + fileStem(s);
      if (const auto [it, fresh] = stems.emplace(stem, s); !fresh) {
        fail("{}: speakers \"{}\" and \"{}\" would both be drawn to {}.{}", t.path(), it->second, s, stem, o.format);
      }
      const std::string path = out(stem);
      jobs.push_back({path, [&o, s, path, series = bySpeaker[s]] { poseFigure(path, o, s, series); }});
    }
  }
  if (jobs.empty()) fail("{}: its CSVs have no rows to draw", o.input);
  makeFolders(o.output, "--out");
  std::vector<std::string> written;
  for (const auto& [path, draw] : jobs) {
    draw();
    written.push_back(path);
  }
  return written;
}

}  // namespace posetalk
