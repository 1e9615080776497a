#include "planner_core/perception/onnx_detector.hpp"

#include <opencv2/core.hpp>
#include <opencv2/dnn.hpp>
#include <opencv2/imgproc.hpp>

#include <filesystem>
#include <stdexcept>

namespace sf::perception {

struct OnnxDetector::Impl {
  cv::dnn::Net net;
};

OnnxDetector::OnnxDetector(const std::string& model_path, const NanoDetParams& params)
    : impl_(std::make_unique<Impl>()), params_(params) {
  if (!std::filesystem::exists(model_path))
    throw std::runtime_error("ONNX model " + model_path + " does not exist");
  try {
    impl_->net = cv::dnn::readNetFromONNX(model_path);
  } catch (const cv::Exception& e) {
    throw std::runtime_error("ONNX model " + model_path + " cannot be loaded: " + e.what());
  }
  if (impl_->net.empty())
    throw std::runtime_error("ONNX model " + model_path + " holds no network");
}

OnnxDetector::~OnnxDetector() = default;

std::vector<Detection> OnnxDetector::detect(const sensor::RgbdFrame& frame) {
  const auto& rgb = frame.rgb;
  const cv::Mat image(rgb.height, rgb.width, CV_8UC3, const_cast<std::uint8_t*>(rgb.data.data()));
  cv::Mat bgr, resized, normalized;
  cv::cvtColor(image, bgr, cv::COLOR_RGB2BGR);
  cv::resize(bgr, resized, cv::Size(params_.input_width, params_.input_height));
  resized.convertTo(normalized, CV_32FC3);
  const cv::Scalar mean(params_.mean_bgr[0], params_.mean_bgr[1], params_.mean_bgr[2]);
  const cv::Scalar inv_std(1.0 / params_.std_bgr[0], 1.0 / params_.std_bgr[1],
                           1.0 / params_.std_bgr[2]);
  cv::subtract(normalized, mean, normalized);
  cv::multiply(normalized, inv_std, normalized);
  const cv::Mat blob = cv::dnn::blobFromImage(normalized);  // NCHW, no further scaling
  impl_->net.setInput(blob);
  const cv::Mat out = impl_->net.forward();
  if (out.dims != 3 || out.size[0] != 1)
    throw std::runtime_error("NanoDet output must be 1 x priors x channels");
  std::vector<Detection> dets = decodeNanoDet(out.ptr<float>(), out.size[1], out.size[2], params_);
  dets = nonMaximumSuppression(std::move(dets), params_.nms_iou);
  const float sx = static_cast<float>(rgb.width) / params_.input_width;
  const float sy = static_cast<float>(rgb.height) / params_.input_height;
  for (Detection& d : dets) {
    d.box = {d.box.u0 * sx, d.box.v0 * sy, d.box.u1 * sx, d.box.v1 * sy};
    d.frame_sequence = frame.sequence;
  }
  return dets;
}

}  // namespace sf::perception
