#ifndef RACKSCAN_SERVICES_SPEECH_INTENT_PRONUNCIATION_DICTIONARY_H_
#define RACKSCAN_SERVICES_SPEECH_INTENT_PRONUNCIATION_DICTIONARY_H_

// The recognition dictionary: the entries of a CMU-format pronunciation dictionary for the grammar's words,
// optionally with each word's non-rhotic pronunciation added.

#include <istream>
#include <set>
#include <string>
#include <vector>

namespace rackscan::speech {

// `phones` (CMU phones, no stress marks) as a non-rhotic accent says them: an R not followed by a vowel is not
// pronounced, and an ER not followed by a vowel is a schwa (AH). "start" S T AA R T -> S T AA T, "meter"
// M IY T ER -> M IY T AH, "report" R IY P AO R T -> R IY P AO T; a pronunciation without such an R is
// returned unchanged. British (RP, Lancashire), New York and Caribbean English are non-rhotic; the CMU
// dictionary is American and rhotic.
std::vector<std::string> NonRhoticPronunciation(const std::vector<std::string>& phones);

// The word of a dictionary entry or a hypothesis word: "left(2)" -> "left".
std::string DictionaryBaseWord(const std::string& entry);

struct GrammarDictionary {
  std::string text;               // Dictionary lines, "word phones" and "word(N) phones" for alternatives.
  std::set<std::string> missing;  // Words asked for that the dictionary does not have.
};

// The entries of `cmu_dictionary` (lines "word phones...", alternatives "word(2) phones...") whose word is in
// `words`, in the dictionary's order. With `add_non_rhotic`, each word also gets the non-rhotic form of each of
// its pronunciations that has none among them yet, as a further numbered alternative.
GrammarDictionary SelectGrammarDictionary(std::istream& cmu_dictionary, const std::set<std::string>& words,
                                          bool add_non_rhotic);

}  // namespace rackscan::speech

#endif  // RACKSCAN_SERVICES_SPEECH_INTENT_PRONUNCIATION_DICTIONARY_H_
