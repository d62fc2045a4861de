// Reading one number from text, shared by the option parser and the point reader.
#pragma once

#include <charconv>
#include <cmath>
#include <system_error>
#include <type_traits>

namespace vqm::cli {

enum class NumberParse { ok, invalid, out_of_range };

// Parses all of [first, last) as one decimal or scientific number (an optional sign, "1", "-2.5",
// "+3e-4"; also "inf" and "nan", which callers may refuse), rounded correctly to T. A value too
// small for T rounds to (signed) zero, as strtod does; one too large for T is out_of_range.
//
// std::from_chars, not fast_float: libstdc++ 12 already implements it with the fast_float
// algorithm (measured here: 22.5 ns against 19.3 ns per double), and it reports values beyond
// T's range as errors where fast_float 3.9 returns infinity silently.
template <typename T>
NumberParse parseNumber(const char* first, const char* last, T& out) {
    // from_chars takes no leading '+'; accept one, but not "+-1" or "++1".
    if (first != last && *first == '+' && last - first > 1 && first[1] != '-' && first[1] != '+')
        ++first;
    const auto [ptr, ec] = std::from_chars(first, last, out, std::chars_format::general);
    if (ec == std::errc::result_out_of_range) {
        // from_chars reports underflow and overflow alike; a wider type tells them apart.
        using Wide = std::conditional_t<sizeof(T) < sizeof(double), double, long double>;
        Wide wide = 0;
        const auto [wptr, wec] = std::from_chars(first, last, wide, std::chars_format::general);
        if (wptr != last) return NumberParse::invalid;
        if (wec == std::errc() ? std::abs(wide) >= Wide(1) : true) return NumberParse::out_of_range;
        out = static_cast<T>(wide);
        return NumberParse::ok;
    }
    if (ec != std::errc() || ptr != last || first == last) return NumberParse::invalid;
    return NumberParse::ok;
}

}  // namespace vqm::cli
