#include "stride/runtime/perception_pipeline.hpp"

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <cmath>
#include <limits>

namespace stride::runtime {

namespace {
cv::Mat colourMap(const elevation::TerrainSnapshot& s, const std::vector<float>& v, bool mask_unknown, double lo, double hi,
                  const std::string& title) {
  cv::Mat img(s.rows, s.cols, CV_8UC3);
  for (int r = 0; r < s.rows; ++r) {
    for (int c = 0; c < s.cols; ++c) {
      const size_t i = s.index(r, c);
      cv::Vec3b px(0, 0, 0);
      if (!(mask_unknown && !s.known[i]) && std::isfinite(v[i])) {
        const double a = std::clamp((v[i] - lo) / std::max(1e-9, hi - lo), 0.0, 1.0);
        // blue (low) -> green -> red (high)
        px = cv::Vec3b(static_cast<uint8_t>(255 * std::max(0.0, 1 - 2 * a)), static_cast<uint8_t>(255 * (1 - std::abs(2 * a - 1))),
                       static_cast<uint8_t>(255 * std::max(0.0, 2 * a - 1)));
      }
      img.at<cv::Vec3b>(s.rows - 1 - r, c) = px;  // +y up in the image
    }
  }
  cv::Mat big;
  const int scale = std::max(1, 600 / std::max(s.rows, s.cols));
  cv::resize(img, big, cv::Size(), scale, scale, cv::INTER_NEAREST);
  char label[200];
  std::snprintf(label, sizeof(label), "%s  [%.3f .. %.3f]", title.c_str(), lo, hi);
  cv::putText(big, label, cv::Point(8, 22), cv::FONT_HERSHEY_SIMPLEX, 0.6, cv::Scalar(255, 255, 255), 2, cv::LINE_AA);
  return big;
}
}  // namespace

std::vector<std::string> writeSnapshotImages(const elevation::TerrainSnapshot& s, const std::string& prefix) {
  double lo = std::numeric_limits<double>::infinity(), hi = -lo;
  for (size_t i = 0; i < s.filled.size(); ++i) {
    lo = std::min(lo, static_cast<double>(s.filled[i]));
    hi = std::max(hi, static_cast<double>(s.filled[i]));
  }
  double cmax = 0.0;
  for (float c : s.cost) cmax = std::max(cmax, static_cast<double>(c));
  std::vector<std::string> out;
  auto save = [&](const std::string& name, const cv::Mat& img) {
    const std::string path = prefix + "_" + name + ".png";
    if (cv::imwrite(path, img)) out.push_back(path);
  };
  save("raw", colourMap(s, s.raw, true, lo, hi, "raw heights (black: unknown)"));
  save("filled", colourMap(s, s.filled, false, lo, hi, "filled"));
  save("smooth", colourMap(s, s.smooth, false, lo, hi, "smoothed"));
  save("cost", colourMap(s, s.cost, false, 0.0, cmax, "foothold cost (slope)"));
  std::vector<float> edge(s.edges.size());
  for (size_t i = 0; i < edge.size(); ++i) edge[i] = s.edges[i] ? 1.0f : 0.0f;
  cv::Mat e = colourMap(s, edge, false, 0.0, 1.0, "edges and features");
  const double scale = static_cast<double>(e.cols) / s.cols;
  for (const auto& f : s.features) {
    const cv::Point2d p((f.x - s.origin_x) / s.resolution * scale, (s.rows - 1 - (f.y - s.origin_y) / s.resolution) * scale);
    const cv::Point2d n(std::cos(f.yaw), -std::sin(f.yaw));
    cv::arrowedLine(e, p, p + 30.0 * n, cv::Scalar(255, 255, 255), 2, cv::LINE_AA);
    char label[64];
    std::snprintf(label, sizeof(label), "%+.2f m", f.dz);
    cv::putText(e, label, p + cv::Point2d(6, -6), cv::FONT_HERSHEY_SIMPLEX, 0.45, cv::Scalar(255, 255, 255), 1, cv::LINE_AA);
  }
  save("edges", e);
  return out;
}

}  // namespace stride::runtime
