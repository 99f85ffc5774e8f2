#ifndef RACKSCAN_SERVICES_SPEECH_INTENT_INTENT_GRAMMAR_H_
#define RACKSCAN_SERVICES_SPEECH_INTENT_INTENT_GRAMMAR_H_

// The command language: ONE table of intent definitions (DefaultIntentDefinitions) from which both the text
// parser (IntentGrammar::ParseText, used for typed commands and for recognizer hypotheses) and the
// recognition grammar (IntentGrammar::ToJsgf) are generated, so what can be recognised is exactly what can
// be parsed.
//
// Phrases are written in a JSGF-like expansion syntax: words, `( a | b )` alternatives, `[ a ]` optional
// parts and `<rule>` references to named rules. A rule may fill a slot: each of its alternatives carries the
// slot value it produces (e.g. rule `direction`, alternative "back | backward | backwards" -> "backward").

#include <memory>
#include <string>
#include <vector>

#include "absl/status/statusor.h"
#include "absl/strings/string_view.h"
#include "services/speech_intent/intent.h"

namespace rackscan::speech {

// One alternative of a rule: an expansion and, for slot rules, the value it gives the slot.
struct RuleAlternative {
  std::string expansion;
  std::string value;
};

// A named rule, referenced as <name> from phrases and other rules. `slot` is empty for a plain rule (shared
// wording such as <please>) and names the filled slot otherwise.
struct RuleDefinition {
  std::string name;
  std::string slot;
  std::vector<RuleAlternative> alternatives;
};

// A slot value an intent gets when its phrase did not fill that slot, unless the slot `unless_slot` was
// filled (MOVE gets amount=normal unless metres were said).
struct DefaultSlot {
  std::string slot;
  std::string value;
  std::string unless_slot;
};

struct IntentDefinition {
  IntentType type = IntentType::kNone;
  std::vector<std::string> phrases;  // Expansions; the whole utterance must match one of them.
  std::vector<DefaultSlot> defaults;
};

struct IntentDefinitions {
  std::vector<RuleDefinition> rules;
  std::vector<IntentDefinition> intents;  // Earlier entries win when a text matches several.
};

// Adds to `slots` the defaults `definitions` gives an intent of `type` for the slots not filled (MOVE:
// amount=normal unless metres were given), as ParseText does. So "left" with slots direction=left expects what
// the parser gives, MOVE {amount=normal, direction=left}.
void AddDefaultSlots(const IntentDefinitions& definitions, IntentType type, Slots* slots);

// The command language of the forklift (see README.md for the phrase list).
const IntentDefinitions& DefaultIntentDefinitions();

class IntentGrammar {
 public:
  // Compiles the definitions. INVALID_ARGUMENT for a syntax error in an expansion (with the text and
  // position), a reference to an undefined rule, a recursive rule, a duplicate rule, an intent without
  // phrases, or NONE used as an intent.
  static absl::StatusOr<std::unique_ptr<IntentGrammar>> Create(const IntentDefinitions& definitions);
  ~IntentGrammar();
  IntentGrammar(const IntentGrammar&) = delete;
  IntentGrammar& operator=(const IntentGrammar&) = delete;

  // Parses a typed or recognised command. The text is normalised first (lower case, punctuation dropped,
  // integers 0..10 and "1.5" spelled out, "m" after a number read as "metres"); the whole normalised text
  // must match one phrase. Returns NONE (confidence 0) when nothing matches; otherwise the first matching
  // intent in table order with its slots and defaults, confidence 1 and the normalised transcript.
  Intent ParseText(absl::string_view text) const;

  // The lower-case words of ParseText's normalisation of `text`, for callers that strip a wake phrase.
  static std::vector<std::string> NormalizeWords(absl::string_view text);

  // Whether the recognition grammar also offers the grammar words that are no command alone ("three",
  // "zone", "please") as one-word alternatives, each parsing to NONE.
  enum class LoneWords {
    kOmit,          // Only commands: plain PocketSphinx forces every utterance onto one (the baseline).
    kAsThemselves,  // A lone "three" is heard as "three" and rejected, not forced onto "freeze".
  };

  // A JSGF grammar (V1.0) with one public rule <command> that accepts every phrase of every intent, and with
  // LoneWords::kAsThemselves the rule <lone_word> beside them. When `wake_phrase` is not empty (open
  // microphone) the public rule is `<wake> ( ... )`, so the wake phrase must come first. `grammar_name` must
  // be a JSGF identifier.
  std::string ToJsgf(absl::string_view wake_phrase = "", LoneWords lone_words = LoneWords::kOmit,
                     absl::string_view grammar_name = "rackscan_commands") const;


  // Every word the grammar can produce, sorted, without duplicates (for dictionary checks).
  std::vector<std::string> Vocabulary() const;

  struct Impl;

 private:
  explicit IntentGrammar(std::unique_ptr<Impl> impl);
  std::unique_ptr<Impl> impl_;
};

}  // namespace rackscan::speech

#endif  // RACKSCAN_SERVICES_SPEECH_INTENT_INTENT_GRAMMAR_H_
