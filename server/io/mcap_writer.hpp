// A minimal MCAP writer (https://mcap.dev/spec, major version 0): schemas and channels in
// the data section, messages in zstd-compressed chunks each followed by its message
// indexes, then a summary section (schemas, channels, chunk indexes, statistics) with its
// summary offsets and the footer, CRC-32 on every chunk, the data and the summary. Written
// against the published specification: Debian packages no C++ MCAP library.
// Message log times must be given in non-decreasing order per channel.
#pragma once

#include <cstdint>
#include <map>
#include <string>
#include <string_view>
#include <vector>

namespace amsim::io {

class McapWriter {
 public:
  // `profile` "" (no well-known profile); `library` names the writer in the Header.
  explicit McapWriter(std::string_view library, std::size_t chunk_size = 1 << 20);

  std::uint16_t addSchema(std::string_view name, std::string_view encoding, std::string_view data);
  std::uint16_t addChannel(std::uint16_t schema_id, std::string_view topic, std::string_view message_encoding);
  void addMessage(std::uint16_t channel_id, std::uint64_t log_time_ns, std::string_view data);
  // Closes the last chunk, writes the summary and footer and hands over the file's bytes.
  std::string finish();

 private:
  struct ChunkIndex {
    std::uint64_t start_time, end_time, offset, length, compressed_size, uncompressed_size, index_length;
    std::map<std::uint16_t, std::uint64_t> index_offsets;
  };
  void flushChunk();

  std::string out_;
  std::string schemas_, channels_;   // the records again, for the summary
  std::uint16_t schema_count_ = 0, channel_count_ = 0;
  const std::size_t chunk_size_;
  std::string chunk_;                // uncompressed records of the open chunk
  std::map<std::uint16_t, std::vector<std::pair<std::uint64_t, std::uint64_t>>> chunk_index_;
  std::uint64_t chunk_start_ = 0, chunk_end_ = 0;
  std::vector<ChunkIndex> chunks_;
  std::map<std::uint16_t, std::uint64_t> message_counts_;
  std::map<std::uint16_t, std::uint32_t> sequences_;
  std::uint64_t message_count_ = 0, start_time_ = 0, end_time_ = 0;
};

}  // namespace amsim::io
