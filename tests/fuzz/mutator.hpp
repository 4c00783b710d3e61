#pragma once
/// \file
/// A seeded mutator for the fuzz tests: from seed inputs, byte strings changed the ways that
/// break parsers (bit flips, bytes and tokens that mean something to the format, deleted,
/// repeated and spliced ranges, truncation). The same seed gives the same sequence, so any
/// input that fails is found again by its iteration number; it is also saved to a file.

#include <cstdint>
#include <random>
#include <string>
#include <vector>

namespace runout::test {

class Mutator {
 public:
  /// \param[in] tokens byte strings of meaning to the format under test ("{", "1e999", ...).
  Mutator(std::uint64_t seed, std::vector<std::string> tokens) : random_(seed), tokens_(std::move(tokens)) {}

  /// `seed` changed by one to eight operations; `other` is a second seed to splice from.
  std::string mutate(const std::string& seed, const std::string& other) {
    std::string text = seed;
    const int operations = 1 + static_cast<int>(below(8));
    for (int k = 0; k < operations; ++k) {
      const std::size_t at = text.empty() ? 0 : below(text.size());
      switch (below(8)) {
        case 0:  // one bit
          if (!text.empty()) text[at] = static_cast<char>(text[at] ^ (1 << below(8)));
          break;
        case 1:  // a byte that parsers treat specially
          if (!text.empty()) text[at] = "\0\xff\"{}[],:.-+e0 9\\/\n"[below(19)];
          break;
        case 2:  // a token of the format
          if (!tokens_.empty()) text.insert(at, tokens_[below(tokens_.size())]);
          break;
        case 3: {  // a range removed
          const std::size_t length = below(1 + std::min<std::size_t>(64, text.size() - std::min(at, text.size())));
          text.erase(std::min(at, text.size()), length);
          break;
        }
        case 4: {  // a range repeated
          const std::size_t length = below(1 + std::min<std::size_t>(64, text.size() - std::min(at, text.size())));
          text.insert(std::min(at, text.size()), text.substr(std::min(at, text.size()), length));
          break;
        }
        case 5:  // cut short
          text.resize(at);
          break;
        case 6: {  // a piece of the other seed
          if (other.empty()) break;
          const std::size_t from = below(other.size());
          text.insert(std::min(at, text.size()), other.substr(from, below(1 + std::min<std::size_t>(128, other.size() - from))));
          break;
        }
        default: {  // a number replaced by an extreme one
          static const char* extremes[] = {"0", "-1", "1e308", "-1e308", "1e-308", "4294967296", "9223372036854775808", "NaN", "1e999"};
          const auto digit = text.find_first_of("0123456789", at);
          if (digit == std::string::npos) break;
          const auto end = text.find_first_not_of("0123456789.eE+-", digit);
          text.replace(digit, (end == std::string::npos ? text.size() : end) - digit, extremes[below(9)]);
        }
      }
    }
    return text;
  }

 private:
  std::size_t below(std::size_t bound) { return bound == 0 ? 0 : std::uniform_int_distribution<std::size_t>(0, bound - 1)(random_); }

  std::mt19937_64 random_;
  std::vector<std::string> tokens_;
};

}  // namespace runout::test
