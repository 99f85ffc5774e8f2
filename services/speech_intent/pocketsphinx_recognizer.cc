// PocketSphinx backend of SpeechRecognizer (speech_recognizer.h).
//
// One ps_decoder_t holds two searches over one acoustic model: "grammar" (the JSGF command grammar) and,
// for RejectionMethod::kPhoneLoopRatio, "phones" (a JSGF loop over one-phone words). Each utterance is
// decoded as a whole (batch CMN, full_utt) by each search, so results do not depend on earlier utterances.

#include <pocketsphinx.h>
#include <sphinxbase/err.h>
#include <sphinxbase/fe.h>

#include <algorithm>
#include <cctype>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <ctime>
#include <fstream>
#include <limits>
#include <mutex>
#include <set>
#include <sstream>
#include <unistd.h>
#include <vector>

#include "absl/status/status.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_join.h"
#include "absl/strings/str_split.h"
#include "services/speech_intent/adapt/sendump_mixture_weights.h"
#include "services/speech_intent/pronunciation_dictionary.h"
#include "services/speech_intent/speech_recognizer.h"

namespace rackscan::speech {
namespace {

constexpr char kGrammarSearch[] = "grammar";
constexpr char kPhoneSearch[] = "phones";
// The 39 phones of the CMU dictionary. The phone loop is a JSGF grammar over one-phone "words" named
// "ph_<phone>", decoded with the same context-dependent acoustic model as the command grammar, so that the two
// searches' acoustic scores are directly comparable (PocketSphinx's allphone search with the CI phone set is
// scored on other senones, and with context-dependent phones it is too slow).
constexpr const char* kPhones[] = {"AA", "AE", "AH", "AO", "AW", "AY", "B",  "CH", "D",  "DH", "EH", "ER", "EY",
                                   "F",  "G",  "HH", "IH", "IY", "JH", "K",  "L",  "M",  "N",  "NG", "OW", "OY",
                                   "P",  "R",  "S",  "SH", "T",  "TH", "UH", "UW", "V",  "W",  "Y",  "Z",  "ZH"};
constexpr char kPhoneWordPrefix[] = "ph_";

std::string PhoneWord(const char* phone) {
  std::string w = kPhoneWordPrefix;
  for (const char* c = phone; *c != '\0'; ++c) w.push_back(static_cast<char>(std::tolower(static_cast<unsigned char>(*c))));
  return w;
}

std::string PhoneLoopJsgf() {
  std::vector<std::string> words;
  for (const char* p : kPhones) words.push_back(PhoneWord(p));
  return absl::StrCat("#JSGF V1.0;\n\ngrammar phone_loop;\n\npublic <loop> = ( ", absl::StrJoin(words, " | "), " )+;\n");
}
// Acoustic frames per second of the en-us model (10 ms frame shift).
constexpr double kFramesPerS = 100.0;

struct Segment {
  std::string word;
  int start_frame = 0;
  int end_frame = 0;  // Inclusive.
  // Acoustic score in PocketSphinx's integer log units (the decoder subtracts the best senone score of each
  // frame, so the score is relative to the best state, and shifts by SENSCR_SHIFT); only differences between
  // the two searches over the same frames are used.
  double ascr = 0.0;
  bool filler = false;  // Silence or noise filler inserted by the decoder.
};

bool IsFiller(const std::string& w) {
  return w.empty() || w[0] == '<' || w[0] == '[' || w[0] == '+' || w == "(NULL)";
}

double ThreadCpuSeconds() {
  timespec ts{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  return static_cast<double>(ts.tv_sec) + static_cast<double>(ts.tv_nsec) * 1e-9;
}

bool FileExists(const std::string& path) { return std::ifstream(path).good(); }

// PocketSphinx logs through one process-wide file pointer. With `-logfn`, every ps_init opened the file anew,
// swapped the pointer and closed the old file, which another recognizer could be writing to at that moment
// (the service creates recognizers while others decode). So no recognizer passes `-logfn`; logging is
// switched off once for the process, before the first decoder exists.
void SilencePocketSphinxLog() {
  static std::once_flag once;
  std::call_once(once, [] { err_set_logfp(nullptr); });
}

class PocketSphinxRecognizer : public SpeechRecognizer {
 public:
  PocketSphinxRecognizer(const RecognizerOptions& options, std::shared_ptr<const IntentGrammar> grammar)
      : options_(options), grammar_(std::move(grammar)) {}

  ~PocketSphinxRecognizer() override {
    if (decoder_ != nullptr) ps_free(decoder_);
    if (config_ != nullptr) cmd_ln_free_r(config_);
  }

  absl::Status Init() {
    const std::string hmm = options_.model_dir + "/en-us";
    const std::string dict = options_.model_dir + "/cmudict-en-us.dict";
    std::vector<std::string> missing;
    for (const std::string& f : {hmm + "/mdef", hmm + "/means", dict}) {
      if (!FileExists(f)) missing.push_back(f);
    }
    if (!missing.empty()) {
      return absl::FailedPreconditionError(absl::StrCat("PocketSphinx model files missing: ", absl::StrJoin(missing, ", "),
                                                        " (install pocketsphinx-en-us or set model_dir)"));
    }
    const std::string means = options_.adapted_model_dir + "/means";
    const std::string variances = options_.adapted_model_dir + "/variances";
    const std::string sendump = options_.adapted_model_dir + "/sendump";
    if (!options_.adapted_model_dir.empty()) {
      for (const std::string& f : {means, variances, sendump}) {
        if (!FileExists(f)) missing.push_back(f);
      }
    }
    const std::string remedy = absl::StrCat(" (make them with services/speech_intent/adapt/train_map.sh, or set ",
                                            "adapted_model_dir to \"", kNoAdaptedModel, "\" for the model as installed)");
    if (!missing.empty()) {
      return absl::FailedPreconditionError(
          absl::StrCat("adapted model files missing: ", absl::StrJoin(missing, ", "), remedy));
    }
    if (!options_.adapted_model_dir.empty()) {
      // PocketSphinx does not check a sendump's size and crashes on a truncated one: check it here.
      const absl::StatusOr<SendumpShape> adapted = ReadSendumpShape(sendump);
      const absl::StatusOr<SendumpShape> installed = ReadSendumpShape(hmm + "/sendump");
      if (!adapted.ok()) {
        return absl::FailedPreconditionError(absl::StrCat("adapted model: ", adapted.status().message(), remedy));
      }
      if (installed.ok() && !(*adapted == *installed)) {
        return absl::FailedPreconditionError(absl::StrCat(
            "adapted model: ", sendump, " holds ", adapted->senones, " senones x ", adapted->streams, " streams x ",
            adapted->densities, " densities, the model in ", hmm, " ", installed->senones, " x ", installed->streams,
            " x ", installed->densities, remedy));
      }
    }
    // A dictionary holding only the grammar's words keeps start-up fast and finds missing words.
    std::vector<std::string> vocabulary = grammar_->Vocabulary();
    for (const std::string& w : IntentGrammar::NormalizeWords(options_.wake_phrase)) vocabulary.push_back(w);
    const std::set<std::string> wanted(vocabulary.begin(), vocabulary.end());
    std::ifstream in(dict);
    const GrammarDictionary selected = SelectGrammarDictionary(in, wanted, options_.non_rhotic_pronunciations);
    if (!selected.missing.empty()) {
      return absl::FailedPreconditionError(absl::StrCat("words not in the PocketSphinx dictionary ", dict, ": ",
                                                        absl::StrJoin(selected.missing, ", ")));
    }
    std::ostringstream filtered;
    filtered << selected.text;
    if (options_.rejection != RejectionMethod::kNone) {
      for (const char* p : kPhones) filtered << PhoneWord(p) << " " << p << "\n";
    }
    char dict_path[] = "/tmp/rackscan_speech_dict_XXXXXX";
    const int fd = mkstemp(dict_path);
    if (fd < 0) return absl::InternalError("cannot create a temporary dictionary file in /tmp");
    const std::string text = filtered.str();
    const bool written = write(fd, text.data(), text.size()) == static_cast<ssize_t>(text.size());
    close(fd);
    if (!written) {
      unlink(dict_path);
      return absl::InternalError("cannot write the temporary dictionary file");
    }

    const std::string top_n = std::to_string(options_.top_n_gaussians);
    SilencePocketSphinxLog();
    config_ = cmd_ln_init(nullptr, ps_args(), TRUE, "-hmm", hmm.c_str(), "-dict", dict_path, "-cmn", "batch",
                          "-remove_silence", "no", "-topn", top_n.c_str(), nullptr);
    if (config_ != nullptr && !options_.adapted_model_dir.empty()) {
      cmd_ln_set_str_r(config_, "-mean", means.c_str());
      cmd_ln_set_str_r(config_, "-var", variances.c_str());
      cmd_ln_set_str_r(config_, "-sendump", sendump.c_str());
    }
    if (config_ == nullptr) {
      unlink(dict_path);
      return absl::InternalError("PocketSphinx rejected its configuration");
    }
    decoder_ = ps_init(config_);
    unlink(dict_path);
    if (decoder_ == nullptr) {
      return absl::InternalError(absl::StrCat(
          "PocketSphinx could not load the model in ", hmm,
          options_.adapted_model_dir.empty() ? std::string()
                                             : absl::StrCat(" with the adapted files in ", options_.adapted_model_dir,
                                                            " (a damaged means or variances file?)")));
    }

    // The plain baseline (kNone) gets the commands only; the rejection adds the lone grammar words.
    jsgf_ = grammar_->ToJsgf(options_.wake_phrase, options_.rejection == RejectionMethod::kNone
                                                       ? IntentGrammar::LoneWords::kOmit
                                                       : IntentGrammar::LoneWords::kAsThemselves);
    if (ps_set_jsgf_string(decoder_, kGrammarSearch, jsgf_.c_str()) != 0) {
      return absl::InternalError("PocketSphinx rejected the generated JSGF grammar");
    }
    if (options_.rejection == RejectionMethod::kPhoneLoopRatio) {
      // The phone loop's own language weight, read by PocketSphinx when the search is made.
      const double grammar_lw = cmd_ln_float32_r(config_, "-lw");
      cmd_ln_set_float32_r(config_, "-lw", options_.phone_loop_language_weight);
      const int rc = ps_set_jsgf_string(decoder_, kPhoneSearch, PhoneLoopJsgf().c_str());
      cmd_ln_set_float32_r(config_, "-lw", grammar_lw);
      if (rc != 0) return absl::InternalError("PocketSphinx rejected the phone-loop grammar");
    }
    wake_words_ = IntentGrammar::NormalizeWords(options_.wake_phrase);
    return absl::OkStatus();
  }

  const std::string& Jsgf() const override { return jsgf_; }

  absl::StatusOr<RecognitionResult> Recognize(const Audio16k& utterance) override {
    const auto t0 = std::chrono::steady_clock::now();
    const double cpu0 = ThreadCpuSeconds();
    RecognitionResult result;
    result.audio_s = utterance.DurationS();
    if (utterance.samples.empty()) return absl::InvalidArgumentError("utterance audio is empty");
    if (result.audio_s > options_.max_utterance_s) {
      return absl::InvalidArgumentError(absl::StrCat("utterance is ", result.audio_s, " s long, more than max_utterance_s = ",
                                                     options_.max_utterance_s, " s; endpoint the stream first"));
    }
    auto finish = [&]() {
      result.processing_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
      result.processing_cpu_s = ThreadCpuSeconds() - cpu0;
      return result;
    };
    if (result.audio_s < options_.min_utterance_s) {
      result.rejection_reason = "utterance too short";
      return finish();
    }

    absl::StatusOr<std::vector<Segment>> words = Decode(kGrammarSearch, utterance);
    if (!words.ok()) return words.status();
    std::vector<std::string> hyp_words;
    for (const Segment& s : *words) {
      if (!s.filler) hyp_words.push_back(DictionaryBaseWord(s.word));
    }
    result.hypothesis = absl::StrJoin(hyp_words, " ");
    if (hyp_words.empty()) {
      result.rejection_reason = "no command heard";
      return finish();
    }
    if (options_.rejection == RejectionMethod::kNone) {
      result.confidence = 1.0;
    } else {
      absl::StatusOr<std::vector<Segment>> phones = Decode(kPhoneSearch, utterance);
      if (!phones.ok()) return phones.status();
      result.confidence = WordConfidences(*words, *phones, &result.words);
    }
    if (result.words.empty()) {
      for (const Segment& s : *words) {
        if (s.filler) continue;
        result.words.push_back({DictionaryBaseWord(s.word), s.start_frame / kFramesPerS, (s.end_frame + 1) / kFramesPerS, 1.0});
      }
    }
    // Strip the wake phrase (the grammar puts it first when configured).
    if (!wake_words_.empty()) {
      if (hyp_words.size() < wake_words_.size() || !std::equal(wake_words_.begin(), wake_words_.end(), hyp_words.begin())) {
        result.rejected = true;
        result.rejection_reason = "no wake phrase";
        return finish();
      }
      hyp_words.erase(hyp_words.begin(), hyp_words.begin() + static_cast<long>(wake_words_.size()));
    }
    Intent intent = grammar_->ParseText(absl::StrJoin(hyp_words, " "));
    const double needed =
        intent.type == IntentType::kStop ? options_.stop_min_confidence : options_.min_confidence;
    if (intent.type == IntentType::kNone || result.confidence < needed) {
      result.rejected = true;
      result.rejection_reason =
          intent.type == IntentType::kNone
              ? "hypothesis does not parse"
              : absl::StrCat("confidence ", result.confidence, " below ", needed, " for ", IntentTypeName(intent.type));
      result.intent.transcript = intent.transcript;
      return finish();
    }
    intent.confidence = result.confidence;
    result.intent = std::move(intent);
    return finish();
  }

 private:
  // Runs one search over the whole utterance and returns its non-filler segments.
  absl::StatusOr<std::vector<Segment>> Decode(const char* search, const Audio16k& utterance) {
    if (ps_set_search(decoder_, search) != 0) return absl::InternalError(absl::StrCat("no PocketSphinx search ", search));
    absl::Status primed = EstimateChannelFrom(utterance);
    if (!primed.ok()) return primed;
    if (ps_start_utt(decoder_) != 0) return absl::InternalError("PocketSphinx could not start an utterance");
    if (ps_process_raw(decoder_, utterance.samples.data(), utterance.samples.size(), FALSE, TRUE) < 0) {
      ps_end_utt(decoder_);
      return absl::InternalError("PocketSphinx failed to process the audio");
    }
    if (ps_end_utt(decoder_) != 0) return absl::InternalError("PocketSphinx could not end the utterance");
    std::vector<Segment> segments;
    int32 score = 0;
    if (ps_get_hyp(decoder_, &score) == nullptr) return segments;  // No final state reached.
    for (ps_seg_t* seg = ps_seg_iter(decoder_); seg != nullptr; seg = ps_seg_next(seg)) {
      const char* w = ps_seg_word(seg);
      Segment s;
      s.word = w == nullptr ? "" : w;
      ps_seg_frames(seg, &s.start_frame, &s.end_frame);
      int32 ascr = 0, lscr = 0, lback = 0;
      ps_seg_prob(seg, &ascr, &lscr, &lback);
      s.ascr = ascr;
      if (s.word == "(NULL)") continue;
      s.filler = IsFiller(s.word);
      segments.push_back(std::move(s));
    }
    return segments;
  }

  // Starts a new PocketSphinx stream and runs the front end once over the utterance without decoding, so that
  // its channel estimates (the noise level of the spectral subtraction) come from this utterance alone.
  // PocketSphinx keeps them from one utterance of a stream to the next; without a new stream a result depended
  // on the audio decoded before it, and a new stream with no estimate at all recognises less in noise.
  absl::Status EstimateChannelFrom(const Audio16k& utterance) {
    if (ps_start_stream(decoder_) != 0) return absl::InternalError("PocketSphinx could not start a stream");
    fe_t* front_end = ps_get_fe(decoder_);
    if (front_end == nullptr || fe_start_utt(front_end) != 0) {
      return absl::InternalError("PocketSphinx's front end could not start an utterance");
    }
    constexpr int32 kFramesPerCall = 64;
    const size_t coefficients = static_cast<size_t>(fe_get_output_size(front_end));
    std::vector<mfcc_t> cepstra(kFramesPerCall * coefficients);  // Computed and thrown away.
    std::vector<mfcc_t*> rows(kFramesPerCall);
    for (int32 i = 0; i < kFramesPerCall; ++i) rows[i] = cepstra.data() + i * coefficients;
    const int16* samples = utterance.samples.data();
    size_t left = utterance.samples.size();
    while (left > 0) {
      int32 frames = kFramesPerCall;
      int32 first_frame = 0;
      const size_t before = left;
      if (fe_process_frames(front_end, &samples, &left, rows.data(), &frames, &first_frame) < 0) {
        return absl::InternalError("PocketSphinx's front end failed on the audio");
      }
      if (left == before && frames == 0) break;  // Fewer samples than one frame remain.
    }
    int32 last_frames = 0;
    if (fe_end_utt(front_end, cepstra.data(), &last_frames) < 0) {
      return absl::InternalError("PocketSphinx's front end could not end the utterance");
    }
    return absl::OkStatus();
  }

  // exp(min over words of (grammar log-likelihood - phone-loop log-likelihood) / frames), clamped to (0, 1].
  // The phone loop's score over a word's frames is the phone segments' scores shared out by overlap.
  double WordConfidences(const std::vector<Segment>& words, const std::vector<Segment>& phones,
                                std::vector<RecognizedWord>* out) {
    double min_llr = std::numeric_limits<double>::infinity();
    double grammar_total = 0.0;
    double loop_total = 0.0;
    int speech_frames = 0;
    for (const Segment& w : words) grammar_total += w.ascr;
    for (const Segment& p : phones) loop_total += p.ascr;
    for (const Segment& w : words) {
      if (w.filler) continue;
      const int frames = w.end_frame - w.start_frame + 1;
      if (frames <= 0) continue;
      double loop_ln = 0.0;
      for (const Segment& p : phones) {
        const int overlap = std::min(w.end_frame, p.end_frame) - std::max(w.start_frame, p.start_frame) + 1;
        const int p_frames = p.end_frame - p.start_frame + 1;
        if (overlap > 0 && p_frames > 0) loop_ln += p.ascr * overlap / p_frames;
      }
      const double llr = (w.ascr - loop_ln) / frames;
      out->push_back({DictionaryBaseWord(w.word), w.start_frame / kFramesPerS, (w.end_frame + 1) / kFramesPerS,
                      std::clamp(std::exp(llr / options_.score_units_per_confidence_nat), 0.0, 1.0)});
      min_llr = std::min(min_llr, llr);
      speech_frames += frames;
    }
    if (!std::isfinite(min_llr) || speech_frames == 0) return 0.0;
    const double utterance_llr = (grammar_total - loop_total) / speech_frames;
    const double llr = options_.confidence_measure == ConfidenceMeasure::kUtterance ? utterance_llr : min_llr;
    return std::clamp(std::exp(llr / options_.score_units_per_confidence_nat), 0.0, 1.0);
  }

  RecognizerOptions options_;
  std::shared_ptr<const IntentGrammar> grammar_;
  cmd_ln_t* config_ = nullptr;
  ps_decoder_t* decoder_ = nullptr;
  std::string jsgf_;
  std::vector<std::string> wake_words_;
};

}  // namespace

std::string DefaultAdaptedModelDir() { return RACKSCAN_SPEECH_ADAPTED_MODEL_DIR; }

absl::Status ValidateRecognizerOptions(const RecognizerOptions& o) {
  auto bad = [](const char* field, const char* why) {
    return absl::InvalidArgumentError(absl::StrCat("RecognizerOptions.", field, " ", why));
  };
  if (o.model_dir.empty()) return bad("model_dir", "must not be empty");
  if (!(o.min_confidence >= 0.0 && o.min_confidence <= 1.0)) return bad("min_confidence", "must be within 0..1");
  if (!(o.stop_min_confidence >= 0.0 && o.stop_min_confidence <= 1.0)) return bad("stop_min_confidence", "must be within 0..1");
  if (o.top_n_gaussians < 1 || o.top_n_gaussians > 8) return bad("top_n_gaussians", "must be within 1..8");
  if (!(o.phone_loop_language_weight > 0.0) || !std::isfinite(o.phone_loop_language_weight)) {
    return bad("phone_loop_language_weight", "must be > 0");
  }
  if (!(o.score_units_per_confidence_nat > 0.0) || !std::isfinite(o.score_units_per_confidence_nat)) {
    return bad("score_units_per_confidence_nat", "must be > 0");
  }
  if (!(o.min_utterance_s >= 0.0) || !std::isfinite(o.min_utterance_s)) return bad("min_utterance_s", "must be >= 0 s");
  if (!(o.max_utterance_s > o.min_utterance_s) || !std::isfinite(o.max_utterance_s)) {
    return bad("max_utterance_s", "must be finite and exceed min_utterance_s");
  }
  return absl::OkStatus();
}

absl::StatusOr<std::unique_ptr<SpeechRecognizer>> CreatePocketSphinxRecognizer(
    const RecognizerOptions& options, std::shared_ptr<const IntentGrammar> grammar) {
  if (grammar == nullptr) return absl::InvalidArgumentError("CreatePocketSphinxRecognizer: grammar is null");
  if (absl::Status s = ValidateRecognizerOptions(options); !s.ok()) return s;
  auto recognizer = std::make_unique<PocketSphinxRecognizer>(options, std::move(grammar));
  if (absl::Status s = recognizer->Init(); !s.ok()) return s;
  return std::unique_ptr<SpeechRecognizer>(std::move(recognizer));
}

}  // namespace rackscan::speech
