#include "stride/elevation/terrain_processor.hpp"

#include <Eigen/CholmodSupport>
#include <Eigen/SparseCore>
#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>

namespace stride::elevation {

double TerrainSnapshot::knownFraction() const {
  if (known.empty()) return 0.0;
  size_t k = 0;
  for (uint8_t v : known) k += v ? 1 : 0;
  return static_cast<double>(k) / static_cast<double>(known.size());
}

struct TerrainProcessor::Impl {
  std::vector<int> unknown_index;  // cell -> unknown unknown number, -1 if known
  std::vector<Eigen::Triplet<double>> triplets;
  Eigen::CholmodSupernodalLLT<Eigen::SparseMatrix<double>> solver;
};

TerrainProcessor::TerrainProcessor(const ProcessParams& params) : params_(params), impl_(std::make_unique<Impl>()) {
  if (!(params_.smooth_sigma_m > 0.0) || !(params_.slope_cost_power > 0.0) || !(params_.riser_cost_weight >= 0.0) ||
      !(params_.riser_cost_falloff > 0.0) || !(params_.shadow_fill_radius_m >= 0.0))
    throw std::invalid_argument("TerrainProcessor: smooth_sigma_m, slope_cost_power and riser_cost_falloff must be > 0, "
                                "riser_cost_weight and shadow_fill_radius_m >= 0");
  // OpenCV's own worker threads off (process-wide): they inherited the perception thread's
  // SCHED_FIFO but not where it runs, and spun on the WBC's CPU (with cv::dilate: WBC misses 0.01%
  // -> 4%, the simulator's steps late 854 times in a minute). The maps here are 200 x 200 cells.
  cv::setNumThreads(0);
}
TerrainProcessor::~TerrainProcessor() = default;

namespace {

void fillHoles(const TerrainSnapshot& s, double ground, double w, int n, TerrainProcessor::Impl* impl, std::vector<float>* out);

// Unknown cells in two kinds. Holes (unknown components that do not touch the map border and
// are at most max_hole_cells large: occlusion shadows, dropouts) get a harmonic membrane spanning
// their rim: minimise sum over neighbour pairs (h_i - h_j)^2 with measured cells fixed, plus a
// weak pull w (h_i - ground)^2; one small sparse SPD solve (CHOLMOD) for all holes. Everything
// else unseen takes the height of the nearest measured cell (the terrain continues as seen), or
// the ground height when nothing is measured. Solving the whole unseen map instead costs a
// factorization of tens of thousands of unknowns per cycle (~250 ms here). Then an unknown cell
// with a filled height at least `step` lower within shadow_radius_cells takes that lowest height
// (ProcessParams::shadow_fill_radius_m; the step keeps slopes as they are).
void fillUnknown(const TerrainSnapshot& s, double ground, double w, int max_hole_cells, int shadow_radius_cells, float step,
                 TerrainProcessor::Impl* impl, std::vector<float>* out) {
  const int R = s.rows, C = s.cols;
  *out = s.raw;
  cv::Mat unknown_mask(R, C, CV_8U);
  int known_count = 0;
  for (int r = 0; r < R; ++r)
    for (int c = 0; c < C; ++c) {
      const bool k = s.known[s.index(r, c)] != 0;
      unknown_mask.at<uint8_t>(r, c) = k ? 0 : 255;
      known_count += k ? 1 : 0;
    }
  if (known_count == 0) {
    std::fill(out->begin(), out->end(), static_cast<float>(ground));
    return;
  }
  cv::Mat labels, stats, centroids;
  const int ncomp = cv::connectedComponentsWithStats(unknown_mask, labels, stats, centroids, 4, CV_32S);
  std::vector<uint8_t> is_hole(static_cast<size_t>(ncomp), 0);
  for (int l = 1; l < ncomp; ++l) {
    const int x = stats.at<int>(l, cv::CC_STAT_LEFT), y = stats.at<int>(l, cv::CC_STAT_TOP);
    const int wdt = stats.at<int>(l, cv::CC_STAT_WIDTH), hgt = stats.at<int>(l, cv::CC_STAT_HEIGHT);
    const bool touches_border = x == 0 || y == 0 || x + wdt == C || y + hgt == R;
    is_hole[static_cast<size_t>(l)] = !touches_border && stats.at<int>(l, cv::CC_STAT_AREA) <= max_hole_cells;
  }
  // Nearest measured cell for the unseen regions.
  cv::Mat dist, nearest;
  cv::distanceTransform(unknown_mask, dist, nearest, cv::DIST_L2, cv::DIST_MASK_5, cv::DIST_LABEL_PIXEL);
  std::vector<float> label_height(static_cast<size_t>(known_count + 1), static_cast<float>(ground));
  for (int r = 0; r < R; ++r)
    for (int c = 0; c < C; ++c)
      if (s.known[s.index(r, c)]) label_height[static_cast<size_t>(nearest.at<int>(r, c))] = s.raw[s.index(r, c)];
  auto& uidx = impl->unknown_index;
  uidx.assign(static_cast<size_t>(R) * static_cast<size_t>(C), -1);
  int n = 0;
  for (int r = 0; r < R; ++r)
    for (int c = 0; c < C; ++c) {
      const size_t i = s.index(r, c);
      if (s.known[i]) continue;
      if (is_hole[static_cast<size_t>(labels.at<int>(r, c))]) {
        uidx[i] = n++;
      } else {
        (*out)[i] = label_height[static_cast<size_t>(nearest.at<int>(r, c))];
      }
    }
  if (n > 0) fillHoles(s, ground, w, n, impl, out);
  if (shadow_radius_cells > 0) {
    cv::Mat lowest;
    const cv::Mat filled(R, C, CV_32F, out->data());
    const int k = shadow_radius_cells;
    cv::erode(filled, lowest, cv::getStructuringElement(cv::MORPH_ELLIPSE, cv::Size(2 * k + 1, 2 * k + 1)), cv::Point(-1, -1), 1,
              cv::BORDER_REPLICATE);
    for (int r = 0; r < R; ++r)
      for (int c = 0; c < C; ++c) {
        const size_t i = s.index(r, c);
        if (!s.known[i] && (*out)[i] - lowest.at<float>(r, c) >= step) (*out)[i] = lowest.at<float>(r, c);
      }
  }
}

// The membrane of fillUnknown over the n hole cells numbered in impl->unknown_index.
void fillHoles(const TerrainSnapshot& s, double ground, double w, int n, TerrainProcessor::Impl* impl, std::vector<float>* out) {
  const int R = s.rows, C = s.cols;
  const auto& uidx = impl->unknown_index;
  auto& trip = impl->triplets;
  trip.clear();
  trip.reserve(static_cast<size_t>(n) * 5);
  Eigen::VectorXd b = Eigen::VectorXd::Constant(n, w * ground);
  const int dr[4] = {-1, 1, 0, 0}, dc[4] = {0, 0, -1, 1};
  for (int r = 0; r < R; ++r) {
    for (int c = 0; c < C; ++c) {
      const int u = uidx[s.index(r, c)];
      if (u < 0) continue;
      double diag = w;
      for (int k = 0; k < 4; ++k) {
        const int rr = r + dr[k], cc = c + dc[k];
        if (rr < 0 || cc < 0 || rr >= R || cc >= C) continue;
        diag += 1.0;
        const size_t j = s.index(rr, cc);
        if (uidx[j] >= 0) {
          if (uidx[j] > u) trip.emplace_back(uidx[j], u, -1.0);  // lower triangle only
        } else {
          b[u] += (*out)[j];  // the hole's rim: measured cells
        }
      }
      trip.emplace_back(u, u, diag);
    }
  }
  Eigen::SparseMatrix<double> A(n, n);
  A.setFromTriplets(trip.begin(), trip.end());
  impl->solver.compute(A.selfadjointView<Eigen::Lower>());
  Eigen::VectorXd x;
  const bool ok = impl->solver.info() == Eigen::Success;
  if (ok) x = impl->solver.solve(b);
  for (size_t i = 0; i < uidx.size(); ++i) {
    if (uidx[i] < 0) continue;
    const double v = ok ? x[uidx[i]] : ground;
    (*out)[i] = static_cast<float>(std::isfinite(v) ? v : ground);
  }
}

double sampleBilinear(const TerrainSnapshot& s, const std::vector<float>& m, double x, double y) {
  const double fc = (x - s.origin_x) / s.resolution, fr = (y - s.origin_y) / s.resolution;
  const double c0 = std::clamp(std::floor(fc), 0.0, static_cast<double>(s.cols - 2));
  const double r0 = std::clamp(std::floor(fr), 0.0, static_cast<double>(s.rows - 2));
  const double ax = std::clamp(fc - c0, 0.0, 1.0), ay = std::clamp(fr - r0, 0.0, 1.0);
  const int c = static_cast<int>(c0), r = static_cast<int>(r0);
  const double h00 = m[s.index(r, c)], h01 = m[s.index(r, c + 1)], h10 = m[s.index(r + 1, c)], h11 = m[s.index(r + 1, c + 1)];
  return (1 - ay) * ((1 - ax) * h00 + ax * h01) + ay * ((1 - ax) * h10 + ax * h11);
}

bool knownNear(const TerrainSnapshot& s, double x, double y) {
  const long c = std::lround((x - s.origin_x) / s.resolution), r = std::lround((y - s.origin_y) / s.resolution);
  if (c < 0 || r < 0 || c >= s.cols || r >= s.rows) return false;
  return s.known[s.index(static_cast<int>(r), static_cast<int>(c))] != 0;
}

}  // namespace

std::shared_ptr<const TerrainSnapshot> TerrainProcessor::process(const ElevationMap& map, double robot_x, double robot_y,
                                                                 double robot_yaw, double ground_height) {
  auto snap = std::make_shared<TerrainSnapshot>();
  TerrainSnapshot& s = *snap;
  s.rows = map.rows();
  s.cols = map.cols();
  s.resolution = map.resolution();
  s.origin_x = map.originX();
  s.origin_y = map.originY();
  s.map_time = map.time();
  s.robot_x = robot_x;
  s.robot_y = robot_y;
  s.robot_yaw = robot_yaw;
  const size_t n = static_cast<size_t>(s.rows) * static_cast<size_t>(s.cols);
  s.raw = map.heights();
  s.known.assign(n, 0);
  for (size_t i = 0; i < n; ++i) {
    const float v = map.variances()[i];
    if (std::isfinite(s.raw[i]) && std::isfinite(v)) {
      s.known[i] = 1;
    } else {
      s.raw[i] = std::numeric_limits<float>::quiet_NaN();
    }
  }
  fillUnknown(s, ground_height, params_.unknown_ground_weight,
              static_cast<int>(params_.max_hole_area_m2 / (s.resolution * s.resolution)),
              static_cast<int>(std::lround(params_.shadow_fill_radius_m / s.resolution)), static_cast<float>(params_.edge_min_step_m),
              impl_.get(), &s.filled);

  if (params_.foot_radius_m > 0.0) {
    // max over the disc |d| <= r of filled(p + d) + sqrt(r^2 - |d|^2) - r.
    const double rad = params_.foot_radius_m;
    const int k = static_cast<int>(std::ceil(rad / s.resolution));
    struct Offset {
      int dr, dc;
      float lift;
    };
    std::vector<Offset> disc;
    for (int dr = -k; dr <= k; ++dr)
      for (int dc = -k; dc <= k; ++dc) {
        const double d = s.resolution * std::hypot(dr, dc);
        if (d <= rad) disc.push_back({dr, dc, static_cast<float>(std::sqrt(rad * rad - d * d) - rad)});
      }
    s.foot.resize(n);
    for (int r = 0; r < s.rows; ++r)
      for (int c = 0; c < s.cols; ++c) {
        float best = s.filled[s.index(r, c)];
        for (const Offset& o : disc) {
          const int rr = r + o.dr, cc = c + o.dc;
          if (rr < 0 || cc < 0 || rr >= s.rows || cc >= s.cols) continue;
          best = std::max(best, s.filled[s.index(rr, cc)] + o.lift);
        }
        s.foot[s.index(r, c)] = best;
      }
  }
  const cv::Mat filled(s.rows, s.cols, CV_32F, s.filled.data());
  if (params_.clearance_radius_m > 0.0) {
    const int k = static_cast<int>(std::ceil(params_.clearance_radius_m / s.resolution - 1e-9));
    s.clearance.resize(n);
    cv::Mat widened(s.rows, s.cols, CV_32F, s.clearance.data());
    cv::dilate(filled, widened, cv::getStructuringElement(cv::MORPH_ELLIPSE, cv::Size(2 * k + 1, 2 * k + 1)),
               cv::Point(-1, -1), 1, cv::BORDER_REPLICATE);
  }
  s.smooth.resize(n);
  cv::Mat smooth(s.rows, s.cols, CV_32F, s.smooth.data());
  const double sigma_cells = params_.smooth_sigma_m / s.resolution;
  const int k = 2 * static_cast<int>(std::ceil(3.0 * sigma_cells)) + 1;
  cv::GaussianBlur(filled, smooth, cv::Size(k, k), sigma_cells, sigma_cells, cv::BORDER_REPLICATE);

  cv::Mat gx, gy;
  cv::Sobel(smooth, gx, CV_32F, 1, 0, 3, 1.0 / (8.0 * s.resolution), 0, cv::BORDER_REPLICATE);
  cv::Sobel(smooth, gy, CV_32F, 0, 1, 3, 1.0 / (8.0 * s.resolution), 0, cv::BORDER_REPLICATE);
  s.slope.resize(n);
  s.cost.resize(n);
  cv::Mat slope(s.rows, s.cols, CV_32F, s.slope.data());
  cv::magnitude(gx, gy, slope);
  for (size_t i = 0; i < n; ++i) s.cost[i] = static_cast<float>(params_.slope_cost_weight * std::pow(static_cast<double>(s.slope[i]), params_.slope_cost_power));
  if (params_.riser_cost_weight > 0.0) {
    // The cone max by repeated 4-neighbour dilations, each one cell further and falloff * res lower.
    const float drop = static_cast<float>(params_.riser_cost_falloff * s.resolution);
    float lo = std::numeric_limits<float>::infinity(), hi = -lo;
    for (float v : s.smooth) {
      lo = std::min(lo, v);
      hi = std::max(hi, v);
    }
    const int steps = std::min(static_cast<int>(std::ceil((hi - lo) / drop)), std::max(s.rows, s.cols));
    cv::Mat cone = smooth.clone(), grown;
    const cv::Mat cross = cv::getStructuringElement(cv::MORPH_CROSS, cv::Size(3, 3));
    for (int it = 0; it < steps; ++it) {
      cv::dilate(cone, grown, cross, cv::Point(-1, -1), 1, cv::BORDER_REPLICATE);
      cv::max(cone, grown - drop, cone);
    }
    for (int r = 0; r < s.rows; ++r)
      for (int c = 0; c < s.cols; ++c) {
        const size_t i = s.index(r, c);
        const double rise = std::max(0.0, static_cast<double>(cone.at<float>(r, c) - s.smooth[i]));
        s.cost[i] += static_cast<float>(params_.riser_cost_weight * rise * rise);
      }
  }

  // Edges: a height change of at least edge_min_step across two cells of the filled raw map,
  // between measured cells.
  s.edges.assign(n, 0);
  for (int r = 1; r + 1 < s.rows; ++r) {
    for (int c = 1; c + 1 < s.cols; ++c) {
      const float dx = s.filled[s.index(r, c + 1)] - s.filled[s.index(r, c - 1)];
      const float dy = s.filled[s.index(r + 1, c)] - s.filled[s.index(r - 1, c)];
      const bool measured = s.known[s.index(r, c + 1)] && s.known[s.index(r, c - 1)] && s.known[s.index(r + 1, c)] &&
                            s.known[s.index(r - 1, c)];
      if (measured && std::hypot(dx, dy) >= params_.edge_min_step_m) s.edges[s.index(r, c)] = 255;
    }
  }
  const cv::Mat edges(s.rows, s.cols, CV_8U, s.edges.data());
  std::vector<cv::Vec4i> lines;
  const double min_len = params_.edge_min_length_m / s.resolution;
  cv::HoughLinesP(edges, lines, 1.0, CV_PI / 180.0, static_cast<int>(0.5 * min_len), min_len, 3.0);

  // Merge the parallel duplicates a two-cell-wide edge band produces; keep the longest.
  std::sort(lines.begin(), lines.end(), [](const cv::Vec4i& a, const cv::Vec4i& b) {
    return std::hypot(a[2] - a[0], a[3] - a[1]) > std::hypot(b[2] - b[0], b[3] - b[1]);
  });
  struct Seg {
    double mx, my, ux, uy, len;
  };
  std::vector<Seg> kept;
  for (const auto& l : lines) {
    const double x0 = s.origin_x + l[0] * s.resolution, y0 = s.origin_y + l[1] * s.resolution;
    const double x1 = s.origin_x + l[2] * s.resolution, y1 = s.origin_y + l[3] * s.resolution;
    const double len = std::hypot(x1 - x0, y1 - y0);
    if (len < 1e-9) continue;
    Seg sg{0.5 * (x0 + x1), 0.5 * (y0 + y1), (x1 - x0) / len, (y1 - y0) / len, len};
    bool duplicate = false;
    for (const Seg& o : kept) {
      const double cosang = std::abs(sg.ux * o.ux + sg.uy * o.uy);
      const double perp = std::abs((sg.mx - o.mx) * (-o.uy) + (sg.my - o.my) * o.ux);
      const double along = std::abs((sg.mx - o.mx) * o.ux + (sg.my - o.my) * o.uy);
      if (cosang > std::cos(10.0 * CV_PI / 180.0) && perp < 4.0 * s.resolution && along < 0.5 * (o.len + sg.len)) {
        duplicate = true;
        break;
      }
    }
    if (!duplicate) kept.push_back(sg);
  }
  for (const Seg& sg : kept) {
    double nx = -sg.uy, ny = sg.ux;  // edge normal, oriented away from the robot
    if ((sg.mx - robot_x) * nx + (sg.my - robot_y) * ny < 0.0) {
      nx = -nx;
      ny = -ny;
    }
    const double d = params_.edge_probe_m;
    const double ax = sg.mx - d * nx, ay = sg.my - d * ny, bx = sg.mx + d * nx, by = sg.my + d * ny;
    if (!knownNear(s, ax, ay) || !knownNear(s, bx, by)) continue;
    const double dz = sampleBilinear(s, s.filled, bx, by) - sampleBilinear(s, s.filled, ax, ay);
    if (std::abs(dz) < params_.edge_min_step_m) continue;
    s.features.push_back({sg.mx, sg.my, dz, std::atan2(ny, nx), sg.len});
  }
  std::sort(s.features.begin(), s.features.end(), [&](const TerrainFeature& a, const TerrainFeature& b) {
    return std::hypot(a.x - robot_x, a.y - robot_y) < std::hypot(b.x - robot_x, b.y - robot_y);
  });
  if (static_cast<int>(s.features.size()) > params_.max_features) s.features.resize(static_cast<size_t>(params_.max_features));
  return snap;
}

}  // namespace stride::elevation
