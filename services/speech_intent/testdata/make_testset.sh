#!/usr/bin/env bash
# Builds a synthetic speech-command test set with espeak-ng and sox.
#
#   make_testset.sh [--split tune|test|adapt|small] [--wake "hey forklift"] OUT_DIR
#
# Writes OUT_DIR/wav/*.wav (16 kHz mono s16le) and manifests, one line per utterance,
# `wav_path<TAB>expected_intent<TAB>slots` (paths relative to OUT_DIR, NONE for speech that must be rejected,
# slots `name=value;...`):
#   OUT_DIR/manifest.tsv           every utterance
#   OUT_DIR/manifest_snr20.tsv     ... and one per signal-to-noise ratio (20, 10 and 5 dB)
#   OUT_DIR/transcripts.tsv        `wav_path<TAB>words said`, for acoustic adaptation (adapt/train_map.sh)
#
# Splits (voices never overlap between tune and test, nor do the distractors):
#   tune   voices en-us, en-gb, en-us+f3, en-gb+m3; speeds 140 and 175 wpm; the tune distractors, among them
#          near neighbours of the one-word commands (top, salt, lift, light, candle, ignore, ...).
#          Use it to choose thresholds.
#   test   voices en-gb-scotland, en-029, en-us-nyc, en-gb-x-rp+f4, en-gb-x-gbclan+m7; speeds 130 and 185 wpm;
#          the test distractors (bed, marvin, sheila, happy, ...). Use it to report figures.
#   adapt  voices en-gb-x-gbcwmd (+f2, +m4), en-us+m1, en-us+m6, en-us+f2, en-us+klatt2, en-gb+f1, en-gb+f5,
#          en-gb+m5 (no voice or variant of the tune or test splits); speeds 150 and 165 wpm; 20 and 10 dB; every command and the adapt sentences, which cover the
#          English phones. Acoustic adaptation only (adapt/train_map.sh).
#   small  a few dozen utterances for ctest: 14 commands and 8 distractors, voice en-gb-scotland at
#          160 wpm, 20 dB only.
# With --wake PHRASE every command is said after PHRASE (open microphone), and each command is also said
# once more without it, expected NONE.
#
# Noise: pink noise (even lines) or brown noise (odd lines) cut from one 60 s recording made with `sox -R`
# (repeatable random numbers) at an offset fixed by the line number, so the set is the same on every run.
# Every sox call runs with -R (repeatable dither), so the set is byte-identical on every run.
# SNR = RMS of the espeak-ng utterance / RMS of the added noise. 0.3 s of silence is padded on each side
# before the noise is added.
set -euo pipefail

split=test
wake=""
out=""
while [[ $# -gt 0 ]]; do
  case "$1" in
    --split) split="$2"; shift 2 ;;
    --wake) wake="$2"; shift 2 ;;
    -h|--help) sed -n '2,30p' "$0"; exit 0 ;;
    -*) echo "make_testset.sh: unknown flag $1" >&2; exit 2 ;;
    *) out="$1"; shift ;;
  esac
done
if [[ -z "$out" ]]; then
  echo "usage: make_testset.sh [--split tune|test|adapt|small] [--wake PHRASE] OUT_DIR" >&2
  exit 2
fi
for tool in espeak-ng sox; do
  command -v "$tool" >/dev/null || { echo "make_testset.sh: $tool is not installed" >&2; exit 1; }
done

# text<TAB>intent<TAB>slots
commands_all=$(cat <<'EOF'
stop	STOP	
halt	STOP	
stop now	STOP	
please stop	STOP	
emergency stop	STOP	
start counting	START_COUNT	
start counting in zone three	START_COUNT	zone=3
begin the inventory	START_COUNT	
count the boxes in zone bravo	START_COUNT	zone=B
stop counting	STOP_COUNT	
finish the inventory	STOP_COUNT	
end the count	STOP_COUNT	
explore	EXPLORE	
start exploring	EXPLORE	
explore the warehouse	EXPLORE	
move forward	MOVE	amount=normal;direction=forward
forward	MOVE	amount=normal;direction=forward
left	MOVE	amount=normal;direction=left
right	MOVE	amount=normal;direction=right
go back	MOVE	amount=normal;direction=backward
a little bit to the left	MOVE	amount=little;direction=left
move right a lot	MOVE	amount=lot;direction=right
turn left slightly	MOVE	amount=little;direction=left
move forward two metres	MOVE	direction=forward;metres=2
go back one metre	MOVE	direction=backward;metres=1
three metres forward	MOVE	direction=forward;metres=3
how many boxes	STATUS	
how many boxes have you counted	STATUS	
status report	STATUS	
cancel	CANCEL	
never mind	CANCEL	
cancel that	CANCEL	
EOF
)
commands_small=$(cat <<'EOF'
stop	STOP	
halt	STOP	
start counting	START_COUNT	
start counting in zone three	START_COUNT	zone=3
stop counting	STOP_COUNT	
explore	EXPLORE	
move forward	MOVE	amount=normal;direction=forward
left	MOVE	amount=normal;direction=left
a little bit to the left	MOVE	amount=little;direction=left
move forward two metres	MOVE	direction=forward;metres=2
go back	MOVE	amount=normal;direction=backward
how many boxes	STATUS	
cancel	CANCEL	
never mind	CANCEL	
EOF
)
distractors_tune=$(cat <<'EOF'
house
dog
yes
seven
window
hello
coffee
tomorrow
go
the weather is nice today
where did I put my coffee
let us have lunch at noon
can you hear me
this pallet is very heavy
shop
top
salt
fault
lift
theft
light
night
coward
candle
castle
ignore
explode
EOF
)
distractors_test=$(cat <<'EOF'
bed
marvin
sheila
happy
wow
bird
cat
three
please
I left my keys in the car
the meeting starts at nine
that was a great game last night
we need more tape for these boxes
could you call the office
EOF
)
# Phonetically varied sentences for acoustic adaptation; none holds a tune or test distractor.
sentences_adapt=$(cat <<'EOF'
the quick brown fox jumps over the lazy dog
she sells sea shells by the sea shore
put the red pallet on the upper shelf
a large truck is waiting at the loading dock
check the labels on aisle four before lunch
the forklift battery needs charging every night
we shipped twelve cartons of juice to the north depot
how much wood would a woodchuck chuck
the yellow jacket hangs behind the office door
measure the width of each rack with a laser
EOF
)
distractors_small=$(cat <<'EOF'
bed
marvin
sheila
happy
wow
bird
I left my keys in the car
the meeting starts at nine
EOF
)

case "$split" in
  tune) voices=(en-us en-gb en-us+f3 en-gb+m3); speeds=(140 175); snrs=(20 10 5)
        commands="$commands_all"; distractors="$distractors_tune" ;;
  test) voices=(en-gb-scotland en-029 en-us-nyc en-gb-x-rp+f4 en-gb-x-gbclan+m7); speeds=(130 185); snrs=(20 10 5)
        commands="$commands_all"; distractors="$distractors_test" ;;
  adapt) voices=(en-gb-x-gbcwmd en-gb-x-gbcwmd+f2 en-us+m1 en-gb+f5 en-us+klatt2 en-us+m6 en-gb+f1 en-gb-x-gbcwmd+m4 en-us+f2 en-gb+m5)
         speeds=(150 165); snrs=(20 10)
         commands="$commands_all"; distractors="$sentences_adapt" ;;
  small) voices=(en-gb-scotland); speeds=(160); snrs=(20)
         commands="$commands_small"; distractors="$distractors_small" ;;
  *) echo "make_testset.sh: --split must be tune, test, adapt or small" >&2; exit 2 ;;
esac

mkdir -p "$out/wav"
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT

noise_len_s=60
sox -R -n -r 16000 -c 1 -b 16 "$tmp/pink.wav" synth "$noise_len_s" pinknoise
sox -R -n -r 16000 -c 1 -b 16 "$tmp/brown.wav" synth "$noise_len_s" brownnoise

rms_of() { sox -R "$1" -n stat 2>&1 | awk '/RMS +amplitude/ {print $3}'; }
pink_rms=$(rms_of "$tmp/pink.wav")
brown_rms=$(rms_of "$tmp/brown.wav")

: > "$out/manifest.tsv"
: > "$out/transcripts.tsv"
for snr in "${snrs[@]}"; do : > "$out/manifest_snr${snr}.tsv"; done

# items: text<TAB>intent<TAB>slots
items="$commands"$'\n'"$(printf '%s\n' "$distractors" | awk '{print $0 "\tNONE\t"}')"
index=0
while IFS=$'\t' read -r text intent slots; do
  [[ -z "$text" ]] && continue
  variants=("$text	$intent	$slots")
  if [[ -n "$wake" && "$intent" != NONE ]]; then
    variants=("$wake $text	$intent	$slots" "$text	NONE	")
  fi
  for variant in "${variants[@]}"; do
    IFS=$'\t' read -r say expect slot <<< "$variant"
    for voice in "${voices[@]}"; do
      for speed in "${speeds[@]}"; do
        index=$((index + 1))
        espeak-ng -v "$voice" -s "$speed" -w "$tmp/raw.wav" "$say"
        # 16 kHz mono, peak at -3 dBFS so that adding noise does not clip, 0.3 s pads.
        sox -R "$tmp/raw.wav" -r 16000 -c 1 -b 16 "$tmp/norm.wav" gain -n -3
        sox -R "$tmp/norm.wav" "$tmp/speech.wav" pad 0.3 0.3
        speech_rms=$(rms_of "$tmp/norm.wav")
        duration=$(soxi -D "$tmp/speech.wav")
        for snr in "${snrs[@]}"; do
          if (( index % 2 == 0 )); then noise="$tmp/pink.wav"; noise_rms=$pink_rms; else noise="$tmp/brown.wav"; noise_rms=$brown_rms; fi
          offset=$(awk -v i="$index" -v s="$snr" -v d="$duration" -v n="$noise_len_s" \
            'BEGIN { o = ((i * 7.31 + s * 1.7) % (n - d - 1)); if (o < 0) o = 0; printf "%.3f", o }')
          gain=$(awk -v sr="$speech_rms" -v nr="$noise_rms" -v snr="$snr" 'BEGIN { printf "%.6f", sr / (nr * 10 ^ (snr / 20)) }')
          name=$(printf 'u%04d_snr%02d.wav' "$index" "$snr")
          sox -R "$noise" "$tmp/noise.wav" trim "$offset" "$duration"
          sox -R -m -v 1 "$tmp/speech.wav" -v "$gain" "$tmp/noise.wav" -b 16 "$out/wav/$name" 2>/dev/null
          line="wav/$name	$expect	$slot"
          printf '%s\n' "$line" >> "$out/manifest.tsv"
          printf '%s\n' "$line" >> "$out/manifest_snr${snr}.tsv"
          printf 'wav/%s\t%s\n' "$name" "$say" >> "$out/transcripts.tsv"
        done
      done
    done
  done
done <<< "$items"

echo "make_testset.sh: wrote $(wc -l < "$out/manifest.tsv") utterances to $out (split $split)" >&2
