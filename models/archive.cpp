#include "models/archive.h"

#include "core/artifacts.h"
#include "core/errors.h"
#include "core/zip_archive.h"

namespace wmfc {

void load_checked_archive(torch::serialize::InputArchive& archive,
                          const std::filesystem::path& file, const std::string& refusal) {
  const std::string bytes = read_text(file);
  if (const auto damage = zip_archive_damage(bytes)) {
    throw DataError(file.string() + ": " + refusal + ": " + *damage);
  }
  try {
    archive.load_from(bytes.data(), bytes.size());
  } catch (const c10::Error& e) {
    throw DataError(file.string() + ": " + refusal + ": " + e.what_without_backtrace());
  } catch (const std::exception& e) {  // torch::jit::ErrorReport: a module pickle it cannot parse
    throw DataError(file.string() + ": " + refusal + ": " + e.what());
  }
}

}  // namespace wmfc
