#include "server/io/mcap_writer.hpp"

#include <zlib.h>
#include <zstd.h>

#include <algorithm>
#include <stdexcept>

namespace amsim::io {

namespace {

constexpr char kMagic[] = {'\x89', 'M', 'C', 'A', 'P', '0', '\r', '\n'};
enum Op : std::uint8_t {
  kHeader = 0x01, kFooter = 0x02, kSchema = 0x03, kChannel = 0x04, kMessage = 0x05, kChunk = 0x06,
  kMessageIndex = 0x07, kChunkIndex = 0x08, kStatistics = 0x0B, kSummaryOffset = 0x0E, kDataEnd = 0x0F,
};

template <class T>
void le(std::string& out, T v) {
  for (std::size_t i = 0; i < sizeof(T); ++i) out.push_back(static_cast<char>((static_cast<std::uint64_t>(v) >> (8 * i)) & 0xff));
}
void str(std::string& out, std::string_view s) {
  le<std::uint32_t>(out, static_cast<std::uint32_t>(s.size()));
  out.append(s);
}
// <opcode><u64 length><content>
void record(std::string& out, std::uint8_t op, std::string_view content) {
  out.push_back(static_cast<char>(op));
  le<std::uint64_t>(out, content.size());
  out.append(content);
}
std::uint32_t crc(std::string_view bytes) {
  return static_cast<std::uint32_t>(
      crc32(crc32(0L, Z_NULL, 0), reinterpret_cast<const Bytef*>(bytes.data()), static_cast<uInt>(bytes.size())));
}

}  // namespace

McapWriter::McapWriter(std::string_view library, std::size_t chunk_size) : chunk_size_(chunk_size) {
  out_.append(kMagic, sizeof kMagic);
  std::string header;
  str(header, "");
  str(header, library);
  record(out_, kHeader, header);
}

std::uint16_t McapWriter::addSchema(std::string_view name, std::string_view encoding, std::string_view data) {
  const std::uint16_t id = ++schema_count_;
  std::string content;
  le<std::uint16_t>(content, id);
  str(content, name);
  str(content, encoding);
  str(content, data);
  record(out_, kSchema, content);
  record(schemas_, kSchema, content);
  return id;
}

std::uint16_t McapWriter::addChannel(std::uint16_t schema_id, std::string_view topic, std::string_view encoding) {
  const std::uint16_t id = ++channel_count_;
  std::string content;
  le<std::uint16_t>(content, id);
  le<std::uint16_t>(content, schema_id);
  str(content, topic);
  str(content, encoding);
  le<std::uint32_t>(content, 0);  // metadata: an empty map
  record(out_, kChannel, content);
  record(channels_, kChannel, content);
  message_counts_[id] = 0;
  return id;
}

void McapWriter::addMessage(std::uint16_t channel_id, std::uint64_t t, std::string_view data) {
  if (chunk_.empty()) chunk_start_ = chunk_end_ = t;
  chunk_start_ = std::min(chunk_start_, t);
  chunk_end_ = std::max(chunk_end_, t);
  chunk_index_[channel_id].emplace_back(t, chunk_.size());
  chunk_.push_back(static_cast<char>(kMessage));
  le<std::uint64_t>(chunk_, 2 + 4 + 8 + 8 + data.size());
  le<std::uint16_t>(chunk_, channel_id);
  le<std::uint32_t>(chunk_, sequences_[channel_id]++);
  le<std::uint64_t>(chunk_, t);
  le<std::uint64_t>(chunk_, t);
  chunk_.append(data);
  if (message_count_ == 0) start_time_ = end_time_ = t;
  start_time_ = std::min(start_time_, t);
  end_time_ = std::max(end_time_, t);
  ++message_count_;
  ++message_counts_[channel_id];
  if (chunk_.size() >= chunk_size_) flushChunk();
}

void McapWriter::flushChunk() {
  if (chunk_.empty()) return;
  std::string compressed(ZSTD_compressBound(chunk_.size()), '\0');
  const std::size_t n = ZSTD_compress(compressed.data(), compressed.size(), chunk_.data(), chunk_.size(), 3);
  if (ZSTD_isError(n)) throw std::runtime_error(std::string("zstd: ") + ZSTD_getErrorName(n));
  compressed.resize(n);

  ChunkIndex index{};
  index.start_time = chunk_start_;
  index.end_time = chunk_end_;
  index.offset = out_.size();
  index.compressed_size = compressed.size();
  index.uncompressed_size = chunk_.size();
  std::string content;
  le<std::uint64_t>(content, chunk_start_);
  le<std::uint64_t>(content, chunk_end_);
  le<std::uint64_t>(content, chunk_.size());
  le<std::uint32_t>(content, crc(chunk_));
  str(content, "zstd");
  le<std::uint64_t>(content, compressed.size());
  content.append(compressed);
  record(out_, kChunk, content);
  index.length = out_.size() - index.offset;

  const std::uint64_t indexes_start = out_.size();
  for (const auto& [channel, entries] : chunk_index_) {
    index.index_offsets[channel] = out_.size();
    std::string mi;
    le<std::uint16_t>(mi, channel);
    le<std::uint32_t>(mi, static_cast<std::uint32_t>(entries.size() * 16));
    for (const auto& [t, offset] : entries) {
      le<std::uint64_t>(mi, t);
      le<std::uint64_t>(mi, offset);
    }
    record(out_, kMessageIndex, mi);
  }
  index.index_length = out_.size() - indexes_start;
  chunks_.push_back(std::move(index));
  chunk_.clear();
  chunk_index_.clear();
}

std::string McapWriter::finish() {
  flushChunk();
  std::string data_end;
  le<std::uint32_t>(data_end, crc(out_));
  record(out_, kDataEnd, data_end);

  const std::uint64_t summary_start = out_.size();
  struct Group {
    std::uint8_t op;
    std::uint64_t start, length;
  };
  std::vector<Group> groups;
  auto group = [&](std::uint8_t op, const std::string& records) {
    if (records.empty()) return;
    groups.push_back({op, out_.size(), records.size()});
    out_.append(records);
  };
  group(kSchema, schemas_);
  group(kChannel, channels_);
  std::string chunk_indexes;
  for (const auto& c : chunks_) {
    std::string ci;
    le<std::uint64_t>(ci, c.start_time);
    le<std::uint64_t>(ci, c.end_time);
    le<std::uint64_t>(ci, c.offset);
    le<std::uint64_t>(ci, c.length);
    le<std::uint32_t>(ci, static_cast<std::uint32_t>(c.index_offsets.size() * 10));
    for (const auto& [channel, offset] : c.index_offsets) {
      le<std::uint16_t>(ci, channel);
      le<std::uint64_t>(ci, offset);
    }
    le<std::uint64_t>(ci, c.index_length);
    str(ci, "zstd");
    le<std::uint64_t>(ci, c.compressed_size);
    le<std::uint64_t>(ci, c.uncompressed_size);
    record(chunk_indexes, kChunkIndex, ci);
  }
  group(kChunkIndex, chunk_indexes);
  std::string stats;
  le<std::uint64_t>(stats, message_count_);
  le<std::uint16_t>(stats, schema_count_);
  le<std::uint32_t>(stats, channel_count_);
  le<std::uint32_t>(stats, 0);  // attachments
  le<std::uint32_t>(stats, 0);  // metadata
  le<std::uint32_t>(stats, static_cast<std::uint32_t>(chunks_.size()));
  le<std::uint64_t>(stats, start_time_);
  le<std::uint64_t>(stats, end_time_);
  le<std::uint32_t>(stats, static_cast<std::uint32_t>(message_counts_.size() * 10));
  for (const auto& [channel, count] : message_counts_) {
    le<std::uint16_t>(stats, channel);
    le<std::uint64_t>(stats, count);
  }
  std::string stats_record;
  record(stats_record, kStatistics, stats);
  group(kStatistics, stats_record);

  const std::uint64_t summary_offset_start = out_.size();
  for (const auto& g : groups) {
    std::string so;
    so.push_back(static_cast<char>(g.op));
    le<std::uint64_t>(so, g.start);
    le<std::uint64_t>(so, g.length);
    record(out_, kSummaryOffset, so);
  }
  // The footer's CRC covers the summary, the summary offsets and the footer up to itself.
  std::string footer_start;
  footer_start.push_back(static_cast<char>(kFooter));
  le<std::uint64_t>(footer_start, 8 + 8 + 4);
  le<std::uint64_t>(footer_start, summary_start);
  le<std::uint64_t>(footer_start, summary_offset_start);
  out_.append(footer_start);
  le<std::uint32_t>(out_, crc(std::string_view(out_).substr(summary_start)));
  out_.append(kMagic, sizeof kMagic);
  return std::move(out_);
}

}  // namespace amsim::io
