#pragma once
// A minimal SVG writer for benchmark plots: world coordinates in, a fixed-size
// picture out (y up), with axes and labels done by the caller.

#include <Eigen/Core>

#include <cstdio>
#include <sstream>
#include <string>
#include <vector>

namespace sf::bench {

class Svg {
 public:
  /// Maps the world box [x0, x1] x [y0, y1] onto a width x height picture.
  Svg(double x0, double y0, double x1, double y1, int width, int height, int margin = 40)
      : x0_(x0), y0_(y0), x1_(x1), y1_(y1), w_(width), h_(height), m_(margin) {}

  double px(double x) const { return m_ + (x - x0_) / (x1_ - x0_) * (w_ - 2 * m_); }
  double py(double y) const { return h_ - m_ - (y - y0_) / (y1_ - y0_) * (h_ - 2 * m_); }

  void rect(double xa, double ya, double xb, double yb, const std::string& fill,
            const std::string& stroke = "none") {
    out_ << "<rect x='" << px(std::min(xa, xb)) << "' y='" << py(std::max(ya, yb)) << "' width='"
         << std::abs(px(xb) - px(xa)) << "' height='" << std::abs(py(yb) - py(ya)) << "' fill='"
         << fill << "' stroke='" << stroke << "'/>\n";
  }
  void polyline(const std::vector<Eigen::Vector2d>& pts, const std::string& stroke,
                double width = 1.5, const std::string& dash = "") {
    if (pts.empty()) return;
    out_ << "<polyline fill='none' stroke='" << stroke << "' stroke-width='" << width << "'";
    if (!dash.empty()) out_ << " stroke-dasharray='" << dash << "'";
    out_ << " points='";
    for (const auto& p : pts) out_ << px(p.x()) << "," << py(p.y()) << " ";
    out_ << "'/>\n";
  }
  void polygon(const std::vector<Eigen::Vector2d>& pts, const std::string& fill,
               const std::string& stroke, double opacity = 0.3) {
    out_ << "<polygon fill='" << fill << "' fill-opacity='" << opacity << "' stroke='" << stroke
         << "' points='";
    for (const auto& p : pts) out_ << px(p.x()) << "," << py(p.y()) << " ";
    out_ << "'/>\n";
  }
  void circle(double x, double y, double r_px, const std::string& fill) {
    out_ << "<circle cx='" << px(x) << "' cy='" << py(y) << "' r='" << r_px << "' fill='" << fill
         << "'/>\n";
  }
  void text(double x_px, double y_px, const std::string& s, int size = 12,
            const std::string& anchor = "start") {
    out_ << "<text x='" << x_px << "' y='" << y_px << "' font-family='sans-serif' font-size='"
         << size << "' text-anchor='" << anchor << "'>" << s << "</text>\n";
  }
  /// Axes along the plot box with ticks every `dx`, `dy`.
  void axes(double dx, double dy, const std::string& xlabel, const std::string& ylabel) {
    polyline({{x0_, y0_}, {x1_, y0_}}, "#333", 1);
    polyline({{x0_, y0_}, {x0_, y1_}}, "#333", 1);
    char buf[32];
    for (double x = x0_; x <= x1_ + 1e-9; x += dx) {
      std::snprintf(buf, sizeof buf, "%g", x);
      text(px(x), py(y0_) + 15, buf, 10, "middle");
    }
    for (double y = y0_; y <= y1_ + 1e-9; y += dy) {
      std::snprintf(buf, sizeof buf, "%g", y);
      text(px(x0_) - 5, py(y) + 4, buf, 10, "end");
    }
    text(w_ / 2.0, h_ - 5, xlabel, 12, "middle");
    out_ << "<text x='12' y='" << h_ / 2.0
         << "' font-family='sans-serif' font-size='12' text-anchor='middle' "
         << "transform='rotate(-90 12 " << h_ / 2.0 << ")'>" << ylabel << "</text>\n";
  }
  std::string str() const {
    std::ostringstream s;
    s << "<svg xmlns='http://www.w3.org/2000/svg' width='" << w_ << "' height='" << h_
      << "' viewBox='0 0 " << w_ << " " << h_
      << "'>\n<rect width='100%' height='100%' fill='white'/>\n"
      << out_.str() << "</svg>\n";
    return s.str();
  }

 private:
  double x0_, y0_, x1_, y1_;
  int w_, h_, m_;
  std::ostringstream out_;
};

}  // namespace sf::bench
