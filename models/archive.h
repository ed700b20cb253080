// Opening a checkpoint file (`best.pt`, `last.pt`, `tokenizer.pt`) as a LibTorch archive.
#pragma once

#include <filesystem>
#include <string>

#include <torch/serialize/input-archive.h>

namespace wmfc {

// Reads `file` into memory, checks the zip records (core/zip_archive.h: LibTorch's importer can
// crash on a damaged record instead of raising an error) and loads the checked bytes into
// `archive`. Every failure is a DataError "<file>: <refusal>: <problem>", e.g.
// "best.pt: cannot read checkpoint: record 'archive/data.pkl' fails its CRC-32 check (the file
// was altered)"; a missing file is the caller's to report first.
void load_checked_archive(torch::serialize::InputArchive& archive,
                          const std::filesystem::path& file, const std::string& refusal);

}  // namespace wmfc
