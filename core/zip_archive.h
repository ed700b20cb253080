// Integrity of a zip archive, the container of LibTorch's checkpoints (`torch::save`,
// `OutputArchive::save_to`: PyTorch's zip format: tensors stored, TorchScript code deflated).
//
// LibTorch's reader trusts the records it is given: a damaged TorchScript record can crash it
// (docs/reliability.md, finding 12) instead of raising an error. A checkpoint is therefore read
// into memory, checked here (directory, headers, every record's CRC-32), and only then handed to
// `InputArchive::load_from(data, size)`, so the bytes checked are the bytes loaded.
#pragma once

#include <cstdint>
#include <optional>
#include <string>
#include <string_view>

namespace wmfc {

// The first problem found in a zip archive's bytes, or nullopt when it is intact: an
// end-of-central-directory record (zip64 too) that points inside the file; every directory
// entry complete, a file (not a folder), stored or deflated (methods 0 and 8), its local header
// at the offset it names with the same name, its bytes inside the file (a deflated record
// inflating to the size the directory gives); and each record's CRC-32 equal to the one the
// directory records. The problem is one phrase for a message after "<file>: ", e.g.
// "record 'archive/data.pkl' fails its CRC-32 check (the file was altered)".
std::optional<std::string> zip_archive_damage(std::string_view archive);

// CRC-32 (ISO-HDLC, as zip and zlib compute it) of `bytes`.
std::uint32_t crc32_of(std::string_view bytes);

}  // namespace wmfc
