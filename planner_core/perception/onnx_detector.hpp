#pragma once
// OnnxDetector: NanoDet-Plus (or a model with the same output layout) run by
// OpenCV DNN on the frame's RGB image. Loaded only when a model path is
// configured; a model that cannot be loaded is a clear error at construction.

#include "planner_core/perception/detection.hpp"
#include "planner_core/perception/nanodet_decoder.hpp"

#include <memory>
#include <string>

namespace sf::perception {

class OnnxDetector final : public Detector {
 public:
  /// Throws std::runtime_error naming the file when the model cannot be read.
  OnnxDetector(const std::string& model_path, const NanoDetParams& params = {});
  ~OnnxDetector() override;
  std::vector<Detection> detect(const sensor::RgbdFrame& frame) override;
  std::string_view name() const override { return "OnnxDetector(NanoDet-Plus)"; }

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
  NanoDetParams params_;
};

}  // namespace sf::perception
