// The experiment's model classes (DESIGN §4 "The general decision": classes are data) — the
// classes with a world model, a calibration band and a detector: success and one known failure
// today, in this order — and PerClass<T>, one value per model class, indexed by VideoClass.
// OOD is a decision, not a model class: indexing a PerClass with it throws RuntimeError. Names
// of per-class CSV columns and JSON keys come from the class name: class_key("eta", kFailure) =
// "eta_failure".
#pragma once

#include <array>
#include <cstddef>
#include <string>
#include <utility>

#include "core/manifest.h"

namespace wmfc {

inline constexpr std::array<VideoClass, 2> kModelClasses = {VideoClass::kSuccess,
                                                            VideoClass::kFailure};
// Every class a video can have (manifest order): the model classes, then OOD.
inline constexpr std::array<VideoClass, 3> kVideoClasses = {VideoClass::kSuccess,
                                                            VideoClass::kFailure, VideoClass::kOod};

bool is_model_class(VideoClass c);
// RuntimeError: `c` is not a model class (the message names it and the model classes).
[[noreturn]] void throw_not_a_model_class(VideoClass c);
// Position of `c` in kModelClasses; RuntimeError when it is not a model class.
inline std::size_t model_class_index(VideoClass c) {
  for (std::size_t i = 0; i < kModelClasses.size(); ++i) {
    if (kModelClasses[i] == c) return i;
  }
  throw_not_a_model_class(c);
}
// "<field>_<class>", e.g. "p_success".
std::string class_key(const std::string& field, VideoClass c);

template <typename T>
class PerClass {
 public:
  static_assert(kModelClasses.size() == 2, "PerClass(success, failure) lists every class");

  PerClass() = default;
  // The values in kModelClasses order.
  PerClass(T success, T failure) : values_{std::move(success), std::move(failure)} {}

  T& operator[](VideoClass c) { return values_[model_class_index(c)]; }
  const T& operator[](VideoClass c) const { return values_[model_class_index(c)]; }

  // `for (auto [c, value] : per_class)`: (class, reference to its value) in kModelClasses order.
  template <typename Value>
  class Iterator {
   public:
    Iterator(Value* values, std::size_t i) : values_(values), i_(i) {}
    std::pair<VideoClass, Value&> operator*() const { return {kModelClasses[i_], values_[i_]}; }
    Iterator& operator++() {
      ++i_;
      return *this;
    }
    bool operator!=(const Iterator& o) const { return i_ != o.i_; }

   private:
    Value* values_;
    std::size_t i_;
  };
  Iterator<T> begin() { return {values_.data(), 0}; }
  Iterator<T> end() { return {values_.data(), values_.size()}; }
  Iterator<const T> begin() const { return {values_.data(), 0}; }
  Iterator<const T> end() const { return {values_.data(), values_.size()}; }

  bool operator==(const PerClass& o) const { return values_ == o.values_; }
  bool operator!=(const PerClass& o) const { return values_ != o.values_; }

 private:
  std::array<T, kModelClasses.size()> values_{};
};

}  // namespace wmfc
