// One row of numbers from an SQL query on a recording (tests read what the recorder wrote).
#pragma once

#include <gtest/gtest.h>
#include <sqlite3.h>

#include <string>
#include <vector>

namespace forestpilot::testing {

// The frames with their expert label as a column, as schema 1 had it: use in place of "frames".
inline constexpr const char* kFramesWithExpertLabel =
    "(SELECT f.*, l.value AS expert_label FROM frames f LEFT JOIN labels l ON "
    "l.segment_id = f.segment_id AND l.frame_index = f.frame_index AND l.source = 'expert')";

inline std::vector<double> query_row(const std::string& db, const std::string& sql) {
  sqlite3* h = nullptr;
  EXPECT_EQ(sqlite3_open_v2(db.c_str(), &h, SQLITE_OPEN_READONLY, nullptr), SQLITE_OK) << db;
  sqlite3_stmt* st = nullptr;
  EXPECT_EQ(sqlite3_prepare_v2(h, sql.c_str(), -1, &st, nullptr), SQLITE_OK) << sqlite3_errmsg(h);
  std::vector<double> row;
  if (st && sqlite3_step(st) == SQLITE_ROW)
    for (int c = 0; c < sqlite3_column_count(st); ++c) row.push_back(sqlite3_column_double(st, c));
  sqlite3_finalize(st);
  sqlite3_close(h);
  return row;
}

}  // namespace forestpilot::testing
