#pragma once
// Headless PNG frames of the simulation: an EGL surfaceless (Mesa) context, MuJoCo's offscreen
// buffer, a camera tracking the robot's base. (No OSMesa fallback in the same process: once
// libEGL is loaded, MuJoCo's GL loader takes eglGetProcAddress even with OSMesa current.)

#include <memory>
#include <string>

struct mjModel_;
struct mjData_;

namespace stride::sim {

class Renderer {
 public:
  // Throws std::runtime_error when no GL context can be made (the message says which backends failed).
  Renderer(const mjModel_* model, int width, int height, int track_body, double azimuth_deg = 135.0,
           double elevation_deg = -18.0, double distance_m = 2.2);
  ~Renderer();
  Renderer(const Renderer&) = delete;
  Renderer& operator=(const Renderer&) = delete;

  // Renders the current state and writes a PNG; throws on write failure.
  void renderPng(const mjData_* data, const std::string& path);
  const std::string& backend() const { return backend_; }

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
  std::string backend_;
};

}  // namespace stride::sim
