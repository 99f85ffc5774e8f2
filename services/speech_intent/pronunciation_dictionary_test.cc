#include "services/speech_intent/pronunciation_dictionary.h"

#include <sstream>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

namespace rackscan::speech {
namespace {

using ::testing::ElementsAre;
using ::testing::IsEmpty;

std::vector<std::string> Phones(const std::string& text) {
  std::vector<std::string> phones;
  std::istringstream in(text);
  for (std::string p; in >> p;) phones.push_back(p);
  return phones;
}

TEST(NonRhoticPronunciationTest, DropsAnRThatNoVowelFollows) {
  EXPECT_EQ(NonRhoticPronunciation(Phones("S T AA R T")), Phones("S T AA T"));        // start
  EXPECT_EQ(NonRhoticPronunciation(Phones("F AA R")), Phones("F AA"));                // far
  EXPECT_EQ(NonRhoticPronunciation(Phones("F AO R W ER D")), Phones("F AO W AH D"));  // forward
}

TEST(NonRhoticPronunciationTest, KeepsAnRBeforeAVowel) {
  EXPECT_EQ(NonRhoticPronunciation(Phones("R AY T")), Phones("R AY T"));                      // right
  EXPECT_EQ(NonRhoticPronunciation(Phones("R IY P AO R T")), Phones("R IY P AO T"));          // report
  EXPECT_EQ(NonRhoticPronunciation(Phones("IH N V AH N T AO R IY")), Phones("IH N V AH N T AO R IY"));  // inventory
}

TEST(NonRhoticPronunciationTest, MakesAFinalErASchwaAndKeepsOneBeforeAVowel) {
  EXPECT_EQ(NonRhoticPronunciation(Phones("M IY T ER")), Phones("M IY T AH"));          // metre
  EXPECT_EQ(NonRhoticPronunciation(Phones("M IY T ER Z")), Phones("M IY T AH Z"));      // metres
  EXPECT_EQ(NonRhoticPronunciation(Phones("T ER N")), Phones("T AH N"));                // turn
  EXPECT_EQ(NonRhoticPronunciation(Phones("ER IY")), Phones("ER IY"));
  EXPECT_EQ(NonRhoticPronunciation(Phones("S T AA P")), Phones("S T AA P"));            // stop: no R
  EXPECT_THAT(NonRhoticPronunciation({}), IsEmpty());
}

constexpr char kDictionary[] =
    "forward F AO R W ER D\n"
    "left L EH F T\n"
    "start S T AA R T\n"
    "stop S T AA P\n"
    "zone Z OW N\n"
    "zone(2) Z OW R N\n"
    "not_a_line\n";

TEST(SelectGrammarDictionaryTest, KeepsTheAskedWordsInTheDictionarysOrder) {
  std::istringstream in(kDictionary);
  const GrammarDictionary d = SelectGrammarDictionary(in, {"stop", "forward", "zone"}, false);
  EXPECT_EQ(d.text, "forward F AO R W ER D\nstop S T AA P\nzone Z OW N\nzone(2) Z OW R N\n");
  EXPECT_THAT(d.missing, IsEmpty());
}

TEST(SelectGrammarDictionaryTest, AddsEachNewNonRhoticFormAsTheNextAlternative) {
  std::istringstream in(kDictionary);
  const GrammarDictionary d = SelectGrammarDictionary(in, {"start", "stop", "zone"}, true);
  // "zone(2)"'s non-rhotic form is "zone"'s own, so it is not added twice; "stop" has no R.
  EXPECT_EQ(d.text, "start S T AA R T\nstart(2) S T AA T\nstop S T AA P\nzone Z OW N\nzone(2) Z OW R N\n");
}

TEST(SelectGrammarDictionaryTest, NamesTheMissingWords) {
  std::istringstream in(kDictionary);
  const GrammarDictionary d = SelectGrammarDictionary(in, {"stop", "forklift", "hey"}, true);
  EXPECT_THAT(d.missing, ElementsAre("forklift", "hey"));
  EXPECT_EQ(d.text, "stop S T AA P\n");
}

}  // namespace
}  // namespace rackscan::speech
