#include "services/speech_intent/intent_grammar.h"

#include <memory>
#include <string>

#include "absl/strings/str_split.h"
#include "gmock/gmock.h"
#include "gtest/gtest.h"

namespace rackscan::speech {
namespace {

using ::testing::Contains;
using ::testing::HasSubstr;
using ::testing::Not;

class IntentGrammarTest : public ::testing::Test {
 protected:
  void SetUp() override {
    absl::StatusOr<std::unique_ptr<IntentGrammar>> g = IntentGrammar::Create(DefaultIntentDefinitions());
    ASSERT_TRUE(g.ok()) << g.status();
    grammar_ = std::move(*g);
  }
  // "TYPE {slots}" for compact expectations.
  std::string Parse(const std::string& text) const {
    const Intent i = grammar_->ParseText(text);
    return IntentTypeName(i.type) + " {" + FormatSlots(i.slots) + "}";
  }
  std::unique_ptr<IntentGrammar> grammar_;
};

TEST_F(IntentGrammarTest, SingleWordsAreCommands) {
  EXPECT_EQ(Parse("stop"), "STOP {}");
  EXPECT_EQ(Parse("left"), "MOVE {amount=normal;direction=left}");
  EXPECT_EQ(Parse("right"), "MOVE {amount=normal;direction=right}");
  EXPECT_EQ(Parse("forward"), "MOVE {amount=normal;direction=forward}");
  EXPECT_EQ(Parse("back"), "MOVE {amount=normal;direction=backward}");
  EXPECT_EQ(Parse("explore"), "EXPLORE {}");
  EXPECT_EQ(Parse("cancel"), "CANCEL {}");
  EXPECT_EQ(Parse("status"), "STATUS {}");
  EXPECT_EQ(Parse("halt"), "STOP {}");
}

// A manifest may write "left" as MOVE direction=left, as the issue does; its expected slots get the default the
// parser adds, so that it is compared with what the parser gives.
TEST_F(IntentGrammarTest, ExpectedSlotsGetTheParsersDefaults) {
  Slots left = {{"direction", "left"}};
  AddDefaultSlots(DefaultIntentDefinitions(), IntentType::kMove, &left);
  EXPECT_EQ(left, grammar_->ParseText("left").slots);
  Slots metres = {{"direction", "forward"}, {"metres", "2"}};
  AddDefaultSlots(DefaultIntentDefinitions(), IntentType::kMove, &metres);
  EXPECT_EQ(metres, (Slots{{"direction", "forward"}, {"metres", "2"}})) << "no amount beside metres";
  Slots stop;
  AddDefaultSlots(DefaultIntentDefinitions(), IntentType::kStop, &stop);
  EXPECT_TRUE(stop.empty());
}

TEST_F(IntentGrammarTest, StopPhrasingsAreStop) {
  for (const char* text : {"Stop!", "please stop", "stop please", "emergency stop", "stop now", "stop the robot",
                           "freeze", "STOP MOVING"}) {
    EXPECT_EQ(Parse(text), "STOP {}") << text;
  }
}

TEST_F(IntentGrammarTest, StopCountingIsNotStop) {
  EXPECT_EQ(Parse("stop counting"), "STOP_COUNT {}");
  EXPECT_EQ(Parse("finish the inventory"), "STOP_COUNT {}");
  EXPECT_EQ(Parse("end the count"), "STOP_COUNT {}");
}

TEST_F(IntentGrammarTest, StartCountWithAndWithoutZone) {
  EXPECT_EQ(Parse("start counting"), "START_COUNT {}");
  EXPECT_EQ(Parse("begin the inventory"), "START_COUNT {}");
  EXPECT_EQ(Parse("please start a new count"), "START_COUNT {}");
  EXPECT_EQ(Parse("start counting in zone three"), "START_COUNT {zone=3}");
  EXPECT_EQ(Parse("Start counting in zone 3."), "START_COUNT {zone=3}");
  EXPECT_EQ(Parse("count the boxes in zone bravo"), "START_COUNT {zone=B}");
  EXPECT_EQ(Parse("count zone delta"), "START_COUNT {zone=D}");
  EXPECT_EQ(Parse("count zone A"), "START_COUNT {zone=A}");
  EXPECT_EQ(Parse("start counting in zone f"), "START_COUNT {zone=F}");
  EXPECT_EQ(Parse("count zone g"), "NONE {}") << "zones run A to F";
  EXPECT_EQ(Parse("what's the status"), "STATUS {}");
}

TEST_F(IntentGrammarTest, MoveWithAmounts) {
  EXPECT_EQ(Parse("a little bit to the left"), "MOVE {amount=little;direction=left}");
  EXPECT_EQ(Parse("move a little to the right"), "MOVE {amount=little;direction=right}");
  EXPECT_EQ(Parse("turn left slightly"), "MOVE {amount=little;direction=left}");
  EXPECT_EQ(Parse("move right a lot"), "MOVE {amount=lot;direction=right}");
  EXPECT_EQ(Parse("go forward a long way"), "MOVE {amount=lot;direction=forward}");
  EXPECT_EQ(Parse("go to the left"), "MOVE {amount=normal;direction=left}");
  EXPECT_EQ(Parse("drive straight ahead"), "MOVE {amount=normal;direction=forward}");
  EXPECT_EQ(Parse("reverse"), "MOVE {amount=normal;direction=backward}");
  EXPECT_EQ(Parse("move backwards please"), "MOVE {amount=normal;direction=backward}");
}

TEST_F(IntentGrammarTest, MoveWithMetresInWordsAndDigits) {
  EXPECT_EQ(Parse("move forward two metres"), "MOVE {direction=forward;metres=2}");
  EXPECT_EQ(Parse("go back one metre"), "MOVE {direction=backward;metres=1}");
  EXPECT_EQ(Parse("three meters forward"), "MOVE {direction=forward;metres=3}");
  EXPECT_EQ(Parse("move forward 2 m"), "MOVE {direction=forward;metres=2}");
  EXPECT_EQ(Parse("move forward 2m"), "MOVE {direction=forward;metres=2}");
  EXPECT_EQ(Parse("go forward 3 m."), "MOVE {direction=forward;metres=3}");
  EXPECT_EQ(Parse("back 10 metres"), "MOVE {direction=backward;metres=10}");
  EXPECT_EQ(Parse("left half a metre"), "MOVE {direction=left;metres=0.5}");
  EXPECT_EQ(Parse("forward 1.5 metres"), "MOVE {direction=forward;metres=1.5}");
  EXPECT_EQ(Parse("move forward one and a half meters"), "MOVE {direction=forward;metres=1.5}");
}

TEST_F(IntentGrammarTest, StatusAndCancel) {
  EXPECT_EQ(Parse("How many boxes?"), "STATUS {}");
  EXPECT_EQ(Parse("how many boxes have you counted"), "STATUS {}");
  EXPECT_EQ(Parse("what is the status"), "STATUS {}");
  EXPECT_EQ(Parse("status report"), "STATUS {}");
  EXPECT_EQ(Parse("never mind"), "CANCEL {}");
  EXPECT_EQ(Parse("cancel that"), "CANCEL {}");
  EXPECT_EQ(Parse("abort"), "CANCEL {}");
}

TEST_F(IntentGrammarTest, RejectsTextThatIsNotWhollyACommand) {
  for (const char* text : {"", "   ", "bed", "marvin", "sheila", "happy", "go", "please", "three", "metres",
                           "I left my keys in the car", "don't stop", "left left", "move forward eleven metres",
                           "stop counting boxes now", "how many", "count"}) {
    const Intent i = grammar_->ParseText(text);
    EXPECT_EQ(i.type, IntentType::kNone) << "'" << text << "' -> " << IntentTypeName(i.type);
    EXPECT_EQ(i.confidence, 0.0);
  }
}

TEST_F(IntentGrammarTest, ReturnsNormalisedTranscriptAndFullConfidence) {
  const Intent i = grammar_->ParseText("  Move FORWARD, 2 m! ");
  EXPECT_EQ(i.type, IntentType::kMove);
  EXPECT_EQ(i.transcript, "move forward two metres");
  EXPECT_EQ(i.confidence, 1.0);
}

TEST_F(IntentGrammarTest, JsgfHasOnePublicRuleAndEveryIntent) {
  const std::string jsgf = grammar_->ToJsgf();
  EXPECT_THAT(jsgf, HasSubstr("#JSGF V1.0;"));
  EXPECT_THAT(jsgf, HasSubstr("public <command> = <intent_stop> | <intent_stop_count>"));
  EXPECT_THAT(jsgf, HasSubstr("<direction> = "));
  EXPECT_THAT(jsgf, HasSubstr("<intent_cancel> = "));
  EXPECT_THAT(jsgf, Not(HasSubstr("<wake>")));
}

TEST_F(IntentGrammarTest, JsgfOffersTheGrammarWordsThatAreNoCommandAloneAsThemselves) {
  EXPECT_THAT(grammar_->ToJsgf(), Not(HasSubstr("<lone_word>")));
  const std::string jsgf = grammar_->ToJsgf("", IntentGrammar::LoneWords::kAsThemselves);
  const size_t start = jsgf.find("<lone_word> = ");
  ASSERT_NE(start, std::string::npos);
  const std::string rule = jsgf.substr(start, jsgf.find(';', start) - start);
  std::vector<std::string> words = absl::StrSplit(rule.substr(std::string("<lone_word> = ").size()), " | ");
  for (const char* w : {"three", "zone", "please", "metres", "the"}) {
    EXPECT_THAT(words, Contains(w)) << w;
  }
  // Words that are a command on their own stay commands only.
  for (const char* w : {"stop", "left", "halt", "freeze", "cancel", "explore", "forward"}) {
    EXPECT_THAT(words, Not(Contains(w))) << w;
  }
  // Each lone word parses to NONE: the recogniser's hypothesis "three" is rejected, not forced onto a command.
  for (const std::string& w : words) EXPECT_EQ(grammar_->ParseText(w).type, IntentType::kNone) << w;
  EXPECT_THAT(jsgf, HasSubstr("| <lone_word>;"));
}

TEST_F(IntentGrammarTest, JsgfWithWakePhrasePutsItFirst) {
  const std::string jsgf = grammar_->ToJsgf("Hey, Forklift");
  EXPECT_THAT(jsgf, HasSubstr("<wake> = hey forklift;"));
  EXPECT_THAT(jsgf, HasSubstr("public <command> = <wake> ( <intent_stop> |"));
}

TEST_F(IntentGrammarTest, VocabularyHoldsEveryWordOnce) {
  const std::vector<std::string> v = grammar_->Vocabulary();
  EXPECT_TRUE(std::is_sorted(v.begin(), v.end()));
  EXPECT_EQ(std::adjacent_find(v.begin(), v.end()), v.end());
  for (const char* w : {"stop", "left", "metres", "bravo", "inventory", "boxes"}) {
    EXPECT_NE(std::find(v.begin(), v.end(), w), v.end()) << w;
  }
}

TEST(IntentGrammarCreateTest, RejectsMalformedDefinitions) {
  IntentDefinitions unbalanced;
  unbalanced.intents = {{IntentType::kStop, {"(stop | halt"}, {}}};
  absl::StatusOr<std::unique_ptr<IntentGrammar>> g = IntentGrammar::Create(unbalanced);
  ASSERT_FALSE(g.ok());
  EXPECT_THAT(std::string(g.status().message()), HasSubstr("missing ')'"));

  IntentDefinitions undefined;
  undefined.intents = {{IntentType::kMove, {"go <nowhere>"}, {}}};
  g = IntentGrammar::Create(undefined);
  ASSERT_FALSE(g.ok());
  EXPECT_THAT(std::string(g.status().message()), HasSubstr("undefined rule <nowhere>"));

  IntentDefinitions recursive;
  recursive.rules = {{"a", "", {{"x <b>", ""}}}, {"b", "", {{"y <a>", ""}}}};
  recursive.intents = {{IntentType::kStop, {"<a>"}, {}}};
  g = IntentGrammar::Create(recursive);
  ASSERT_FALSE(g.ok());
  EXPECT_THAT(std::string(g.status().message()), HasSubstr("recursive"));

  IntentDefinitions none_intent;
  none_intent.intents = {{IntentType::kNone, {"hello"}, {}}};
  EXPECT_FALSE(IntentGrammar::Create(none_intent).ok());

  IntentDefinitions upper;
  upper.intents = {{IntentType::kStop, {"Stop"}, {}}};
  EXPECT_FALSE(IntentGrammar::Create(upper).ok());
}

TEST(IntentSlotsTest, FormatsAndParsesSlots) {
  absl::StatusOr<Slots> s = ParseSlots("direction=left; amount=little");
  ASSERT_TRUE(s.ok()) << s.status();
  EXPECT_EQ(FormatSlots(*s), "amount=little;direction=left");
  EXPECT_TRUE(ParseSlots("")->empty());
  EXPECT_FALSE(ParseSlots("direction").ok());
  EXPECT_FALSE(ParseSlots("a=1;a=2").ok());
  EXPECT_EQ(*ParseIntentType("move"), IntentType::kMove);
  EXPECT_FALSE(ParseIntentType("JUMP").ok());
}

}  // namespace
}  // namespace rackscan::speech
