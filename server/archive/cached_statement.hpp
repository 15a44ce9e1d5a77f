// A statement prepared on first use and kept for the life of its connection, for SQL that
// runs once per record or per read. Each use resets it afterwards, so a SELECT read only
// to its first row does not keep its read snapshot open (which would hide later commits
// from this connection and hold back WAL checkpoints).
#pragma once

#include <SQLiteCpp/Database.h>
#include <SQLiteCpp/Statement.h>

#include <memory>

namespace amsim::archive {

class CachedStatement {
 public:
  CachedStatement(SQLite::Database& db, const char* sql) : db_(db), sql_(sql) {}

  class Use {
   public:
    explicit Use(SQLite::Statement& statement) : statement_(statement) {}
    ~Use() { statement_.tryReset(); }
    Use(const Use&) = delete;
    Use& operator=(const Use&) = delete;
    SQLite::Statement& operator*() const { return statement_; }
    SQLite::Statement* operator->() const { return &statement_; }

   private:
    SQLite::Statement& statement_;
  };

  // Every parameter must be bound again: bindings stay from the previous use.
  Use use() {
    if (!statement_) statement_ = std::make_unique<SQLite::Statement>(db_, sql_);
    return Use(*statement_);
  }

 private:
  SQLite::Database& db_;
  const char* sql_;
  std::unique_ptr<SQLite::Statement> statement_;
};

}  // namespace amsim::archive
