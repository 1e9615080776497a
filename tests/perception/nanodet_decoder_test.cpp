#include "planner_core/perception/nanodet_decoder.hpp"
#include "planner_core/perception/onnx_detector.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <vector>

namespace sf::perception {
namespace {

// A synthetic output tensor: all scores zero, distributions flat, except what a test sets.
struct Tensor {
  NanoDetParams p;
  std::vector<float> data;
  explicit Tensor(NanoDetParams params) : p(std::move(params)) {
    data.assign(static_cast<std::size_t>(p.priors()) * p.rowLength(), 0.0f);
  }
  // Row of the prior at grid (x, y) of stride level `level`.
  int row(int level, int x, int y) const {
    int r = 0;
    for (int l = 0; l < level; ++l) {
      const int s = p.strides[static_cast<std::size_t>(l)];
      r += ((p.input_width + s - 1) / s) * ((p.input_height + s - 1) / s);
    }
    const int s = p.strides[static_cast<std::size_t>(level)];
    return r + y * ((p.input_width + s - 1) / s) + x;
  }
  float* at(int row) { return data.data() + static_cast<std::size_t>(row) * p.rowLength(); }
  // Peaked distribution: side distance = bin * stride (logit 30 vs 0: softmax ~ one-hot).
  void setSide(int r, int side, int bin) {
    at(r)[p.num_classes + side * (p.reg_max + 1) + bin] = 30.0f;
  }
};

TEST(NanoDetDecoder, DecodesAPeakedBoxExactly) {
  Tensor t(NanoDetParams{});
  const int r = t.row(0, 10, 5);  // stride 8: centre (80, 40)
  t.at(r)[0] = 0.9f;              // person
  t.setSide(r, 0, 3);             // left 24
  t.setSide(r, 1, 2);             // top 16
  t.setSide(r, 2, 4);             // right 32
  t.setSide(r, 3, 7);             // bottom 56
  const auto dets = decodeNanoDet(t.data.data(), t.p.priors(), t.p.rowLength(), t.p);
  ASSERT_EQ(dets.size(), 1u);
  EXPECT_EQ(dets[0].class_id, kClassPerson);
  EXPECT_FLOAT_EQ(dets[0].score, 0.9f);
  EXPECT_NEAR(dets[0].box.u0, 56, 1e-3);
  EXPECT_NEAR(dets[0].box.v0, 24, 1e-3);
  EXPECT_NEAR(dets[0].box.u1, 112, 1e-3);
  EXPECT_NEAR(dets[0].box.v1, 96, 1e-3);
}

TEST(NanoDetDecoder, DistanceIsTheExpectationOfTheSoftmax) {
  Tensor t(NanoDetParams{});
  const int r = t.row(2, 3, 4);  // stride 32: centre (96, 128)
  t.at(r)[0] = 0.8f;
  // Left side: logits log(1), log(3) on bins 1 and 2, -inf elsewhere -> E = (1*1 + 2*3)/4 = 1.75
  // bins.
  float* left = t.at(r) + t.p.num_classes;
  for (int b = 0; b <= t.p.reg_max; ++b) left[b] = -1e4f;
  left[1] = 0.0f;
  left[2] = std::log(3.0f);
  // Other sides flat: E = (0 + ... + 7) / 8 = 3.5 bins.
  const auto dets = decodeNanoDet(t.data.data(), t.p.priors(), t.p.rowLength(), t.p);
  ASSERT_EQ(dets.size(), 1u);
  EXPECT_NEAR(dets[0].box.u0, 96 - 1.75 * 32, 1e-3);
  EXPECT_NEAR(dets[0].box.v0, 128 - 3.5 * 32, 1e-3);
  EXPECT_NEAR(dets[0].box.u1, 96 + 3.5 * 32, 1e-3);
  EXPECT_NEAR(dets[0].box.v1, 128 + 3.5 * 32, 1e-3);
}

TEST(NanoDetDecoder, ThresholdClassFilterAndLogits) {
  NanoDetParams p;
  Tensor t(p);
  t.at(t.row(0, 1, 1))[0] = 0.2f;   // person below the threshold
  t.at(t.row(0, 2, 2))[2] = 0.95f;  // a car: filtered out (keep_classes = {person})
  t.at(t.row(1, 3, 3))[0] = 0.5f;   // kept
  auto dets = decodeNanoDet(t.data.data(), p.priors(), p.rowLength(), p);
  ASSERT_EQ(dets.size(), 1u);
  EXPECT_FLOAT_EQ(dets[0].score, 0.5f);
  p.keep_classes.clear();
  dets = decodeNanoDet(t.data.data(), p.priors(), p.rowLength(), p);
  EXPECT_EQ(dets.size(), 2u);
  // Raw logits through the sigmoid: logit 0 -> 0.5.
  p.scores_are_logits = true;
  p.keep_classes = {kClassPerson};
  Tensor logits(p);
  for (int r = 0; r < p.priors(); ++r) logits.at(r)[0] = -10.0f;
  logits.at(logits.row(3, 0, 0))[0] = 0.0f;
  dets = decodeNanoDet(logits.data.data(), p.priors(), p.rowLength(), p);
  ASSERT_EQ(dets.size(), 1u);
  EXPECT_NEAR(dets[0].score, 0.5f, 1e-6);
}

TEST(NanoDetDecoder, RejectsATensorOfTheWrongShape) {
  const NanoDetParams p;
  std::vector<float> data(10 * 112);
  EXPECT_THROW(decodeNanoDet(data.data(), 10, 112, p), std::invalid_argument);
  EXPECT_EQ(p.priors(), 52 * 52 + 26 * 26 + 13 * 13 + 7 * 7);  // 3598 for 416 x 416
}

TEST(NonMaximumSuppression, KeepsTheBestOfOverlappingBoxesPerClass) {
  std::vector<Detection> d = {
      {{0, 0, 10, 10}, 0, 0.7f, 0},
      {{1, 1, 11, 11}, 0, 0.9f, 0},    // overlap: keep 0.9
      {{1, 1, 11, 11}, 2, 0.6f, 0},    // other class: kept
      {{50, 50, 60, 60}, 0, 0.4f, 0},  // apart: kept
  };
  const auto kept = nonMaximumSuppression(d, 0.5f);
  ASSERT_EQ(kept.size(), 3u);
  EXPECT_FLOAT_EQ(kept[0].score, 0.9f);
  EXPECT_FLOAT_EQ(kept[1].score, 0.6f);
  EXPECT_FLOAT_EQ(kept[2].score, 0.4f);
}

TEST(OnnxDetector, MissingOrBrokenModelIsAClearError) {
  try {
    OnnxDetector det("/nonexistent/nanodet.onnx");
    FAIL();
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("/nonexistent/nanodet.onnx"), std::string::npos);
  }
  const std::string junk =
      std::string(SAFEFLIGHT_SOURCE_DIR) + "/scenarios/corridor.json";  // not a model
  try {
    OnnxDetector det(junk);
    FAIL();
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("cannot be loaded"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace sf::perception
