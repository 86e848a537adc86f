#include "renderer.hpp"

#include <EGL/egl.h>
#include <EGL/eglext.h>
#include <mujoco/mujoco.h>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include <cstring>
#include <stdexcept>
#include <vector>

namespace stride::sim {

struct Renderer::Impl {
  const mjModel* m = nullptr;
  int width = 0, height = 0;
  EGLDisplay egl_display = EGL_NO_DISPLAY;
  EGLContext egl_context = EGL_NO_CONTEXT;
  mjvScene scene;
  mjrContext context;
  mjvCamera camera;
  mjvOption option;
  std::vector<unsigned char> rgb;

  bool makeEgl(std::string* why) {
    auto get_platform_display =
        reinterpret_cast<PFNEGLGETPLATFORMDISPLAYEXTPROC>(eglGetProcAddress("eglGetPlatformDisplayEXT"));
    if (get_platform_display)
      egl_display = get_platform_display(EGL_PLATFORM_SURFACELESS_MESA, EGL_DEFAULT_DISPLAY, nullptr);
    if (egl_display == EGL_NO_DISPLAY) egl_display = eglGetDisplay(EGL_DEFAULT_DISPLAY);
    EGLint major = 0, minor = 0;
    if (egl_display == EGL_NO_DISPLAY || !eglInitialize(egl_display, &major, &minor)) {
      *why = "EGL: no display";
      return false;
    }
    // MuJoCo renders into its own framebuffer object, so no surface is needed. Mesa's surfaceless
    // platform without a GPU offers no configs at all: then a config-less context
    // (EGL_KHR_no_config_context) is what works.
    const EGLint attribs[] = {EGL_SURFACE_TYPE, EGL_PBUFFER_BIT, EGL_RENDERABLE_TYPE, EGL_OPENGL_BIT, EGL_NONE};
    EGLConfig config = EGL_NO_CONFIG_KHR;
    EGLint n = 0;
    if (!eglChooseConfig(egl_display, attribs, &config, 1, &n) || n < 1) {
      const char* ext = eglQueryString(egl_display, EGL_EXTENSIONS);
      if (!ext || !std::strstr(ext, "EGL_KHR_no_config_context")) {
        *why = "EGL: no config and no EGL_KHR_no_config_context";
        return false;
      }
      config = EGL_NO_CONFIG_KHR;
    }
    if (!eglBindAPI(EGL_OPENGL_API)) {
      *why = "EGL: no OpenGL API";
      return false;
    }
    egl_context = eglCreateContext(egl_display, config, EGL_NO_CONTEXT, nullptr);
    if (egl_context == EGL_NO_CONTEXT ||
        !eglMakeCurrent(egl_display, EGL_NO_SURFACE, EGL_NO_SURFACE, egl_context)) {
      *why = "EGL: context not current";
      return false;
    }
    return true;
  }

  ~Impl() {
    mjr_freeContext(&context);
    mjv_freeScene(&scene);
    if (egl_context != EGL_NO_CONTEXT) {
      eglMakeCurrent(egl_display, EGL_NO_SURFACE, EGL_NO_SURFACE, EGL_NO_CONTEXT);
      eglDestroyContext(egl_display, egl_context);
    }
    if (egl_display != EGL_NO_DISPLAY) eglTerminate(egl_display);
  }
};

Renderer::Renderer(const mjModel* model, int width, int height, int track_body, double azimuth_deg,
                   double elevation_deg, double distance_m)
    : impl_(std::make_unique<Impl>()) {
  Impl& r = *impl_;
  r.m = model;
  r.width = width;
  r.height = height;
  mjv_defaultScene(&r.scene);
  mjr_defaultContext(&r.context);
  std::string why;
  if (!r.makeEgl(&why)) throw std::runtime_error("renderer: no headless GL context (" + why + ")");
  backend_ = "egl-surfaceless";
  if (width > model->vis.global.offwidth || height > model->vis.global.offheight)
    throw std::runtime_error("renderer: frame larger than the model's offscreen buffer");
  mjv_makeScene(model, &r.scene, 4000);
  mjr_makeContext(model, &r.context, mjFONTSCALE_100);
  mjr_setBuffer(mjFB_OFFSCREEN, &r.context);
  mjv_defaultCamera(&r.camera);
  r.camera.type = mjCAMERA_TRACKING;
  r.camera.trackbodyid = track_body;
  r.camera.distance = distance_m;
  r.camera.azimuth = azimuth_deg;
  r.camera.elevation = elevation_deg;
  mjv_defaultOption(&r.option);
  r.rgb.resize(static_cast<size_t>(width) * height * 3);
}

Renderer::~Renderer() = default;

void Renderer::renderPng(const mjData* data, const std::string& path) {
  Impl& r = *impl_;
  const mjrRect viewport{0, 0, r.width, r.height};
  mjv_updateScene(r.m, const_cast<mjData*>(data), &r.option, nullptr, &r.camera, mjCAT_ALL, &r.scene);
  mjr_render(viewport, &r.scene, &r.context);
  mjr_readPixels(r.rgb.data(), nullptr, viewport, &r.context);
  cv::Mat rgb(r.height, r.width, CV_8UC3, r.rgb.data());
  cv::Mat bgr;
  cv::cvtColor(rgb, bgr, cv::COLOR_RGB2BGR);
  cv::flip(bgr, bgr, 0);  // GL rows start at the bottom
  if (!cv::imwrite(path, bgr)) throw std::runtime_error("renderer: cannot write " + path);
}

}  // namespace stride::sim
