#include "core/classes.h"

#include <algorithm>

#include "core/errors.h"

namespace wmfc {

bool is_model_class(VideoClass c) {
  return std::find(kModelClasses.begin(), kModelClasses.end(), c) != kModelClasses.end();
}

void throw_not_a_model_class(VideoClass c) {
  std::string names;
  for (VideoClass m : kModelClasses)
    names += (names.empty() ? "" : ", ") + std::string(to_string(m));
  throw RuntimeError(std::string("'") + to_string(c) +
                     "' is not a model class; the model classes are " + names);
}

std::string class_key(const std::string& field, VideoClass c) {
  return field + "_" + to_string(c);
}

}  // namespace wmfc
