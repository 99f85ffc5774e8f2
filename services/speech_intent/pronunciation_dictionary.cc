#include "services/speech_intent/pronunciation_dictionary.h"

#include <algorithm>
#include <map>
#include <sstream>

#include "absl/strings/str_join.h"
#include "absl/strings/str_split.h"

namespace rackscan::speech {
namespace {

bool IsVowel(const std::string& phone) {
  static const std::set<std::string> kVowels = {"AA", "AE", "AH", "AO", "AW", "AY", "EH", "ER",
                                                "EY", "IH", "IY", "OW", "OY", "UH", "UW"};
  return kVowels.count(phone) != 0;
}

}  // namespace

std::string DictionaryBaseWord(const std::string& entry) {
  const size_t paren = entry.find('(');
  return paren == std::string::npos ? entry : entry.substr(0, paren);
}

std::vector<std::string> NonRhoticPronunciation(const std::vector<std::string>& phones) {
  std::vector<std::string> spoken;
  spoken.reserve(phones.size());
  for (size_t i = 0; i < phones.size(); ++i) {
    const bool vowel_follows = i + 1 < phones.size() && IsVowel(phones[i + 1]);
    if (phones[i] == "R" && !vowel_follows) continue;
    spoken.push_back(phones[i] == "ER" && !vowel_follows ? "AH" : phones[i]);
  }
  return spoken;
}

GrammarDictionary SelectGrammarDictionary(std::istream& cmu_dictionary, const std::set<std::string>& words,
                                          bool add_non_rhotic) {
  // Per word, in first-seen order: its pronunciations.
  std::vector<std::string> order;
  std::map<std::string, std::vector<std::vector<std::string>>> pronunciations;
  std::string line;
  while (std::getline(cmu_dictionary, line)) {
    const size_t space = line.find(' ');
    if (space == std::string::npos) continue;
    const std::string word = DictionaryBaseWord(line.substr(0, space));
    if (words.count(word) == 0) continue;
    std::vector<std::string> phones = absl::StrSplit(line.substr(space + 1), ' ', absl::SkipWhitespace());
    if (phones.empty()) continue;
    auto [it, inserted] = pronunciations.try_emplace(word);
    if (inserted) order.push_back(word);
    it->second.push_back(std::move(phones));
  }
  GrammarDictionary dictionary;
  std::ostringstream text;
  for (const std::string& word : order) {
    std::vector<std::vector<std::string>>& said = pronunciations[word];
    if (add_non_rhotic) {
      const size_t installed = said.size();
      for (size_t i = 0; i < installed; ++i) {
        std::vector<std::string> non_rhotic = NonRhoticPronunciation(said[i]);
        if (std::find(said.begin(), said.end(), non_rhotic) == said.end()) said.push_back(std::move(non_rhotic));
      }
    }
    for (size_t i = 0; i < said.size(); ++i) {
      text << word;
      if (i > 0) text << "(" << i + 1 << ")";
      text << " " << absl::StrJoin(said[i], " ") << "\n";
    }
  }
  for (const std::string& word : words) {
    if (pronunciations.count(word) == 0) dictionary.missing.insert(word);
  }
  dictionary.text = text.str();
  return dictionary;
}

}  // namespace rackscan::speech
