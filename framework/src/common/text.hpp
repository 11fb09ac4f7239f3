// Numbers and durations as text: CSV fields, table cells and the printed epoch lines.
#pragma once

#include <string>
#include <vector>

namespace aacher::host {

// The shortest text that reads back to exactly `v` ("nan", "inf", "-inf" for those): progress.csv, summary.csv.
std::string format_value(double v);

// `v` with `decimals` decimals, e.g. "0.500": table cells and printed lines. "nan", "inf", "-inf" for those, and
// a value that rounds to zero has no minus sign ("0.000", not "-0.000").
std::string fixed(double v, int decimals);

// A wall time for people: "42s", "9m23s", "2h05m"; "?" for a negative or non-finite value.
std::string duration_text(double seconds);

// "1 run", "2 runs": n and the noun, with an s unless n is 1.
std::string count_text(size_t n, const std::string &noun);

// The items with `sep` between them: join({"a", "b"}) is "a, b".
std::string join(const std::vector<std::string> &items, const char *sep = ", ");

}  // namespace aacher::host
