#include "core/classes.h"

#include <gtest/gtest.h>

#include <string>
#include <vector>

#include "core/errors.h"

using wmfc::PerClass;
using wmfc::VideoClass;

TEST(ModelClasses, SuccessThenFailure) {
  EXPECT_EQ(wmfc::kModelClasses.size(), 2u);
  EXPECT_EQ(wmfc::kModelClasses[0], VideoClass::kSuccess);
  EXPECT_EQ(wmfc::kModelClasses[1], VideoClass::kFailure);
  EXPECT_TRUE(wmfc::is_model_class(VideoClass::kFailure));
  EXPECT_FALSE(wmfc::is_model_class(VideoClass::kOod));
  EXPECT_EQ(wmfc::model_class_index(VideoClass::kFailure), 1u);
  EXPECT_EQ(wmfc::class_key("eta_low", VideoClass::kFailure), "eta_low_failure");
  EXPECT_EQ(wmfc::class_key("p", VideoClass::kSuccess), "p_success");
}

TEST(PerClass, IndexedByClassAndBuiltInClassOrder) {
  PerClass<std::string> names{"s", "f"};
  EXPECT_EQ(names[VideoClass::kSuccess], "s");
  EXPECT_EQ(names[VideoClass::kFailure], "f");
  names[VideoClass::kFailure] = "failure";
  const PerClass<std::string>& read = names;
  EXPECT_EQ(read[VideoClass::kFailure], "failure");
  // Default-constructed values.
  const PerClass<double> zero;
  EXPECT_EQ(zero[VideoClass::kSuccess], 0.0);
  EXPECT_EQ(zero[VideoClass::kFailure], 0.0);
  EXPECT_EQ((PerClass<int>{1, 2}), (PerClass<int>{1, 2}));
  EXPECT_NE((PerClass<int>{1, 2}), (PerClass<int>{2, 1}));
}

TEST(PerClass, IteratesOverClassAndValueInOrder) {
  PerClass<int> counts{3, 5};
  std::vector<VideoClass> order;
  std::vector<int> values;
  for (auto [c, n] : counts) {
    order.push_back(c);
    values.push_back(n);
    n *= 10;  // a reference to the element
  }
  EXPECT_EQ(order, (std::vector<VideoClass>{VideoClass::kSuccess, VideoClass::kFailure}));
  EXPECT_EQ(values, (std::vector<int>{3, 5}));
  const PerClass<int>& read = counts;
  int sum = 0;
  for (const auto [c, n] : read)
    sum += n;
  EXPECT_EQ(sum, 80);
}

TEST(PerClass, OodIsNotAModelClass) {
  PerClass<int> counts{3, 5};
  try {
    counts[VideoClass::kOod] = 1;
    FAIL() << "OOD was indexed";
  } catch (const wmfc::RuntimeError& e) {
    EXPECT_STREQ(e.what(), "'ood' is not a model class; the model classes are success, failure");
  }
}
