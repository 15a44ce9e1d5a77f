// Runs of any 6 + n coordinates in the archive: the sample codec at 8 (the paper vehicle),
// 9 (models/arm3_pyp.urdf) and 20 (the most a vehicle has) coordinates is bit-identical
// and refuses what it cannot read back; a run of 9 coordinates is stored and read back
// bit for bit with its count on the row; and an archive written by the previous version
// (schema 6, its blobs sized at 616 bytes a sample with the samples 552 apart, written
// here by SQL and an encoder of that layout kept in this test) opens, migrates and reads
// its runs as 8-coordinate runs.
#include "server/archive/run_store.hpp"
#include "server/archive/sample_codec.hpp"
#include "server/archive/schema.hpp"
#include "server/archive/sqlite_archive.hpp"

#include <SQLiteCpp/Database.h>
#include <SQLiteCpp/Statement.h>
#include "tests/support/temp_dir.hpp"

#include <gtest/gtest.h>

#include <cstring>
#include <limits>
#include <random>

namespace amsim::archive {
namespace {

using nlohmann::json;

struct TempDir : test::TempDir {
  TempDir() : test::TempDir("amsim-archive-coordinates-test") {}
};

sim::Sample randomSample(std::mt19937_64& rng, std::uint64_t step, int m) {
  std::uniform_real_distribution<double> u(-1e3, 1e3);
  sim::Sample s;
  s.step = step;
  s.t = static_cast<double>(step) * 1e-4;
  for (VecN* v : {&s.xi, &s.xi_dot, &s.xi_ref, &s.e, &s.u, &s.f_hat, &s.f, &s.s}) {
    v->resize(m);
    for (int i = 0; i < m; ++i) (*v)[i] = u(rng);
  }
  s.c_hat = Vec3(u(rng), -0.0, std::numeric_limits<double>::denorm_min());
  s.xi[m - 1] = std::numeric_limits<double>::quiet_NaN();  // the last coordinate too is stored as is
  s.u[m - 1] = -std::numeric_limits<double>::infinity();
  return s;
}

std::vector<sim::Sample> chunk(std::mt19937_64& rng, std::uint64_t first, std::size_t n, int m) {
  std::vector<sim::Sample> out;
  for (std::size_t i = 0; i < n; ++i) out.push_back(randomSample(rng, first + i, m));
  return out;
}

// Every stored field, bit for bit, and the vectors' sizes.
::testing::AssertionResult bitEqual(const sim::Sample& a, const sim::Sample& b) {
  auto same = [](const double* x, const double* y, Eigen::Index n) { return std::memcmp(x, y, 8 * n) == 0; };
  if (a.step != b.step || !same(&a.t, &b.t, 1)) return ::testing::AssertionFailure() << "step or t differ";
  const VecN* va[] = {&a.xi, &a.xi_dot, &a.xi_ref, &a.e, &a.u, &a.f_hat, &a.f, &a.s};
  const VecN* vb[] = {&b.xi, &b.xi_dot, &b.xi_ref, &b.e, &b.u, &b.f_hat, &b.f, &b.s};
  for (int i = 0; i < 8; ++i) {
    if (va[i]->size() != vb[i]->size())
      return ::testing::AssertionFailure() << "vector " << i << ": " << va[i]->size() << " vs " << vb[i]->size();
    if (!same(va[i]->data(), vb[i]->data(), va[i]->size())) return ::testing::AssertionFailure() << "vector " << i;
  }
  if (!same(a.c_hat.data(), b.c_hat.data(), 3)) return ::testing::AssertionFailure() << "c_hat";
  return ::testing::AssertionSuccess();
}

class CodecAtCoordinates : public ::testing::TestWithParam<int> {};

TEST_P(CodecAtCoordinates, RoundTripIsBitIdentical) {
  const int m = GetParam();
  std::mt19937_64 rng(static_cast<unsigned>(m));
  const auto samples = chunk(rng, 1, 64, m);
  std::string blob;
  encodeSamples(samples, blob);
  EXPECT_EQ(blob.size(), samples.size() * bytesPerSample(m));
  EXPECT_EQ(bytesPerSample(m), 8 + 8 * (1 + 8 * static_cast<std::size_t>(m) + 3));
  std::vector<sim::Sample> back;
  decodeSamples(blob.data(), blob.size(), m, back);
  ASSERT_EQ(back.size(), samples.size());
  for (std::size_t i = 0; i < samples.size(); ++i) EXPECT_TRUE(bitEqual(samples[i], back[i])) << i;
  // The same bytes read as another count are no whole number of samples, or not these.
  std::vector<sim::Sample> other;
  const int wrong = m == kDof ? 9 : kDof;
  if (blob.size() % bytesPerSample(wrong) != 0) {
    EXPECT_THROW(decodeSamples(blob.data(), blob.size(), wrong, other), std::runtime_error);
  }
}

INSTANTIATE_TEST_SUITE_P(Archive, CodecAtCoordinates, ::testing::Values(kDof, 9, kMaxCoordinates));

TEST(SampleCodec, PaperSamplesArePackedWithoutPadding) {
  // The step and 68 doubles; schema 6's blobs were sized at 616 bytes a sample.
  EXPECT_EQ(kBytesPerSample, 552u);
  EXPECT_EQ(bytesPerSample(kDof), kBytesPerSample);
  EXPECT_EQ(bytesPerSample(kMaxCoordinates), 8u + 8u * (1 + 8 * 20 + 3));
}

TEST(SampleCodec, RefusesSamplesOfMixedSizesAndImpossibleCounts) {
  std::mt19937_64 rng(3);
  auto samples = chunk(rng, 1, 3, 9);
  samples[2].f.resize(8);
  std::string blob;
  EXPECT_THROW(encodeSamples(samples, blob), std::invalid_argument);
  std::vector<sim::Sample> out;
  std::string empty;
  EXPECT_THROW(decodeSamples(empty.data(), 0, -1, out), std::runtime_error);  // 0 is schema 6's layout
  EXPECT_THROW(decodeSamples(empty.data(), 0, kMaxCoordinates + 1, out), std::runtime_error);
}

TEST(SampleCodec, ReadsSchema6BlobsAsEightCoordinateSamples) {
  std::mt19937_64 rng(66);
  const auto samples = chunk(rng, 5, 69, kDof);  // 69 x 616 is also 77 x 552: the layout decides, not the size
  std::string blob(616 * samples.size(), '\0');
  for (std::size_t i = 0; i < samples.size(); ++i) {
    std::string one;
    encodeSamples(&samples[i], 1, one);
    std::memcpy(blob.data() + 552 * i, one.data(), one.size());
  }
  std::vector<sim::Sample> back;
  decodeSamples(blob.data(), blob.size(), kLegacyLayout, back);
  ASSERT_EQ(back.size(), samples.size());
  for (std::size_t i = 0; i < samples.size(); ++i) EXPECT_TRUE(bitEqual(samples[i], back[i])) << i;
}

json describeAtStart(const std::string& id) {
  return {{"id", id}, {"state", "running"}, {"controller", "anftsmc"}, {"scenario_name", "test"},
          {"created_at", 1.0e9}, {"t", 0.0}, {"steps", 0}, {"archive", {{"every_steps", 1}}},
          {"scenario", {{"preset", "paper"}}}, {"mode", "fast"}};
}

TEST(ArchiveCoordinates, ANineCoordinateRunIsStoredAndReadBackBitForBit) {
  TempDir dir;
  std::mt19937_64 rng(9);
  std::vector<sim::Sample> all;
  {
    SqliteArchive archive({dir.path(), OpenMode::kServer});
    archive.runStarted("arm3", describeAtStart("arm3"));
    for (int c = 0; c < 4; ++c) {
      auto part = chunk(rng, 1 + 100 * c, 100, 9);
      all.insert(all.end(), part.begin(), part.end());
      ASSERT_TRUE(archive.appendSamples("arm3", std::move(part)));
    }
    json end = describeAtStart("arm3");
    end["state"] = "finished";
    end["t"] = all.back().t;
    end["steps"] = all.back().step;
    archive.runEnded("arm3", end);
    archive.flush();
  }
  SqliteArchive archive({dir.path(), OpenMode::kReadOnly});
  engine::SampleQuery everything;
  everything.full_archive = true;
  const auto set = archive.samples("arm3", everything);
  ASSERT_TRUE(set.has_value());
  ASSERT_EQ(set->samples.size(), all.size());
  for (std::size_t i = 0; i < all.size(); ++i) EXPECT_TRUE(bitEqual(all[i], set->samples[i])) << i;
  SQLite::Database db(SqliteArchive::databasePath(dir.path()).string(), SQLite::OPEN_READONLY);
  EXPECT_EQ(db.execAndGet("SELECT coordinates FROM runs WHERE id = 'arm3'").getInt(), 9);
  EXPECT_EQ(db.execAndGet("SELECT MIN(coordinates) FROM sample_chunks").getInt(), 9);
  EXPECT_EQ(db.execAndGet("SELECT MAX(coordinates) FROM sample_chunks").getInt(), 9);
}

// The previous version's layout, written independently of sample_codec: per sample the
// step, then t, 8 x 8 coordinates and c_hat (552 bytes), packed from the blob's start, the
// blob sized at 616 bytes a sample (zeros after the samples), as schema 6's codec wrote it.
std::string oldLayout(const std::vector<sim::Sample>& samples) {
  std::string out;
  auto put = [&](const void* p, std::size_t bytes) { out.append(static_cast<const char*>(p), bytes); };
  for (const sim::Sample& s : samples) {
    put(&s.step, 8);
    put(&s.t, 8);
    for (const VecN* v : {&s.xi, &s.xi_dot, &s.xi_ref, &s.e, &s.u, &s.f_hat, &s.f, &s.s}) put(v->data(), 64);
    put(s.c_hat.data(), 24);
  }
  out.resize(616 * samples.size(), '\0');
  return out;
}

TEST(Schema, AnArchiveOfVersion6OpensAndItsRunsReadAsEightCoordinateRuns) {
  TempDir dir;
  const auto path = SqliteArchive::databasePath(dir.path()).string();
  std::mt19937_64 rng(6);
  const auto first = chunk(rng, 0, 50, kDof), second = chunk(rng, 50, 30, kDof);
  {
    // Version 6 is migrations 1..6 (released migrations are never edited); its rows are
    // written by the SQL that version ran.
    SQLite::Database db(path, SQLite::OPEN_READWRITE | SQLite::OPEN_CREATE);
    migrate(db, 6);
    ASSERT_EQ(schemaVersion(db), 6);
    const json describe = {{"id", "v6-run"}, {"state", "finished"}, {"t", second.back().t},
                           {"steps", second.back().step}, {"scenario", {{"preset", "paper"}}},
                           {"archive", {{"every_steps", 1}}}};
    SQLite::Statement run(db,
                          "INSERT INTO runs (id, created_at, state, reason, t, steps, ended_at, describe, "
                          "samples_stored, replay_of, brief) VALUES ('v6-run', 1, 'finished', '', ?, ?, 2, ?, ?, '', '')");
    run.bind(1, second.back().t);
    run.bind(2, static_cast<std::int64_t>(second.back().step));
    run.bind(3, describe.dump());
    run.bind(4, static_cast<std::int64_t>(first.size() + second.size()));
    run.exec();
    for (const auto* part : {&first, &second}) {
      const std::string blob = oldLayout(*part);
      SQLite::Statement c(db,
                          "INSERT INTO sample_chunks (run_id, first_step, last_step, t_first, t_last, count, data) "
                          "VALUES ('v6-run', ?, ?, ?, ?, ?, ?)");
      c.bind(1, static_cast<std::int64_t>(part->front().step));
      c.bind(2, static_cast<std::int64_t>(part->back().step));
      c.bind(3, part->front().t);
      c.bind(4, part->back().t);
      c.bind(5, static_cast<std::int64_t>(part->size()));
      c.bind(6, blob.data(), static_cast<int>(blob.size()));
      c.exec();
    }
  }
  {
    // A reader refuses to migrate (the CLI asks for a server start).
    EXPECT_THROW(SqliteArchive({dir.path(), OpenMode::kReadOnly}), std::exception);
  }
  SqliteArchive archive({dir.path(), OpenMode::kServer});
  {
    SQLite::Database db(path, SQLite::OPEN_READONLY);
    EXPECT_EQ(schemaVersion(db), kSchemaVersion);
    EXPECT_EQ(db.execAndGet("SELECT coordinates FROM runs WHERE id = 'v6-run'").getInt(), kDof);
    // Its chunks are marked as schema 6's layout.
    EXPECT_EQ(db.execAndGet("SELECT COUNT(*) FROM sample_chunks WHERE coordinates = 0").getInt(), 2);
  }
  engine::SampleQuery everything;
  everything.full_archive = true;
  const auto set = archive.samples("v6-run", everything);
  ASSERT_TRUE(set.has_value());
  ASSERT_EQ(set->samples.size(), first.size() + second.size());
  for (std::size_t i = 0; i < set->samples.size(); ++i) {
    const sim::Sample& want = i < first.size() ? first[i] : second[i - first.size()];
    EXPECT_EQ(set->samples[i].xi.size(), kDof);
    EXPECT_TRUE(bitEqual(want, set->samples[i])) << i;
  }
  // A run recorded next to it, by this version, with another count.
  archive.runStarted("new-9", describeAtStart("new-9"));
  std::mt19937_64 rng9(10);
  auto nine = chunk(rng9, 1, 10, 9);
  ASSERT_TRUE(archive.appendSamples("new-9", std::vector<sim::Sample>(nine)));
  archive.flush();
  const auto back = archive.samples("new-9", everything);
  ASSERT_TRUE(back.has_value());
  ASSERT_EQ(back->samples.size(), nine.size());
  for (std::size_t i = 0; i < nine.size(); ++i) EXPECT_TRUE(bitEqual(nine[i], back->samples[i])) << i;
}

}  // namespace
}  // namespace amsim::archive
