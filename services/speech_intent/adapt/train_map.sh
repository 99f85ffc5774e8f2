#!/usr/bin/env bash
# Adapts the PocketSphinx en-us acoustic model to a set of recordings by MAP (maximum a posteriori)
# re-estimation of its Gaussian means, variances and mixture weights with sphinxtrain's bw and map_adapt.
#
#   train_map.sh [--data DIR] [--bin DIR] OUT_DIR
#
# --data DIR  recordings to adapt to: DIR/transcripts.tsv, one line `wav_path<TAB>words said` (paths relative to
#             DIR, 16 kHz mono WAV). Default: the `adapt` split of testdata/make_testset.sh, generated into a
#             temporary folder (espeak-ng voices that neither the tune nor the test split uses).
# --bin DIR   where rackscan-sendump-to-mixw and rackscan-mixw-to-sendump are (default build/bin next to this
#             source tree).
# OUT_DIR     gets `means`, `variances` (s3 files) and `sendump` (the mixture weights in PocketSphinx's 8-bit
#             form), which replace the model's own (RecognizerOptions::adapted_model_dir), and `adaptation.txt`
#             saying what they were made from. Transition matrices stay as installed.
#
# Deterministic: the same recordings give the same files. Needs sphinxtrain and sphinxbase-utils
# (deploy/install_deps.sh). About a minute for the default split on one core.
set -euo pipefail

here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
source_dir="$(cd "$here/../../.." && pwd)"
data=""
bin_dir="$source_dir/build/bin"
out=""
while [[ $# -gt 0 ]]; do
  case "$1" in
    --data) data="$2"; shift 2 ;;
    --bin) bin_dir="$2"; shift 2 ;;
    -h|--help) sed -n '2,18p' "$0"; exit 0 ;;
    -*) echo "train_map.sh: unknown flag $1" >&2; exit 2 ;;
    *) out="$1"; shift ;;
  esac
done
[[ -n "$out" ]] || { echo "usage: train_map.sh [--data DIR] [--bin DIR] OUT_DIR" >&2; exit 2; }

model_root=/usr/share/pocketsphinx/model/en-us
model="$model_root/en-us"
dict="$model_root/cmudict-en-us.dict"
sphinxtrain=/usr/lib/sphinxtrain
for tool in sphinx_fe pocketsphinx_mdef_convert "$sphinxtrain/bw" "$sphinxtrain/map_adapt" \
    "$bin_dir/rackscan-sendump-to-mixw" "$bin_dir/rackscan-mixw-to-sendump"; do
  command -v "$tool" >/dev/null || { echo "train_map.sh: $tool is missing (deploy/install_deps.sh, then build)" >&2; exit 1; }
done
[[ -f "$model/sendump" && -f "$dict" ]] || { echo "train_map.sh: no en-us model in $model_root" >&2; exit 1; }

work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
if [[ -z "$data" ]]; then
  data="$work/data"
  bash "$source_dir/services/speech_intent/testdata/make_testset.sh" --split adapt "$data" 2> "$work/make_testset.log"
fi
[[ -f "$data/transcripts.tsv" ]] || { echo "train_map.sh: $data/transcripts.tsv is missing" >&2; exit 1; }

# The model as sphinxtrain reads it: text mdef, float mixture weights (PocketSphinx ships only the sendump).
mkdir -p "$work/model" "$work/accum" "$work/mfc" "$work/adapted"
cp "$model"/{means,variances,transition_matrices,feat.params,noisedict} "$work/model/"
pocketsphinx_mdef_convert -text "$model/mdef" "$work/model/mdef.txt" 2> "$work/mdef.log"
"$bin_dir/rackscan-sendump-to-mixw" "$model/sendump" "$work/model/mixture_weights" 2> "$work/mixw.log"

# Control and transcription files; words lower case as in the CMU dictionary.
: > "$work/fileids"
: > "$work/transcription"
index=0
while IFS=$'\t' read -r wav words; do
  [[ -z "$wav" ]] && continue
  index=$((index + 1))
  id=$(printf 'a%05d' "$index")
  mkdir -p "$work/wav"
  cp "$data/$wav" "$work/wav/$id.wav"
  echo "$id" >> "$work/fileids"
  printf '<s> %s </s> (%s)\n' "$(tr '[:upper:]' '[:lower:]' <<< "$words")" "$id" >> "$work/transcription"
done < "$data/transcripts.tsv"
missing=$(sed 's/<s> //; s/ <\/s>.*//' "$work/transcription" | tr ' ' '\n' | sort -u |
  while read -r w; do grep -q "^$w " "$dict" || echo "$w"; done)
[[ -z "$missing" ]] || { echo "train_map.sh: words not in $dict: $missing" >&2; exit 1; }

# sphinx_fe's defaults differ from the decoder's front end in two ways: it drops silent frames
# (-remove_silence) and carries its noise estimate from one file to the next, where the decoder keeps every frame
# and takes each utterance's estimate from that utterance. Features made the decoder's way were measured and
# were no better on the held-out voices (README.md, Performance), so the adaptation keeps sphinx_fe's.
sphinx_fe -argfile "$model/feat.params" -samprate 16000 -c "$work/fileids" -di "$work/wav" -do "$work/mfc" \
  -ei wav -eo mfc -mswav yes > "$work/fe.log" 2>&1
# Baum-Welch statistics with the model's own front end settings (feat.params: 1s_c_d_dd, three streams, PTM).
"$sphinxtrain/bw" -hmmdir "$work/model" -moddeffn "$work/model/mdef.txt" -ts2cbfn .ptm. -feat 1s_c_d_dd \
  -svspec 0-12/13-25/26-38 -cmn batch -agc none -dictfn "$dict" -fdictfn "$work/model/noisedict" \
  -ctlfn "$work/fileids" -lsnfn "$work/transcription" -cepdir "$work/mfc" -cepext mfc \
  -accumdir "$work/accum" > "$work/bw.log" 2>&1 || { tail -20 "$work/bw.log" >&2; exit 1; }
"$sphinxtrain/map_adapt" -moddeffn "$work/model/mdef.txt" -ts2cbfn .ptm. -meanfn "$work/model/means" \
  -varfn "$work/model/variances" -mixwfn "$work/model/mixture_weights" -tmatfn "$work/model/transition_matrices" \
  -accumdir "$work/accum" -mapmeanfn "$work/adapted/means" -mapvarfn "$work/adapted/variances" \
  -mapmixwfn "$work/adapted/mixture_weights" -maptmatfn "$work/adapted/transition_matrices" \
  > "$work/map.log" 2>&1 || { tail -20 "$work/map.log" >&2; exit 1; }

mkdir -p "$out"
cp "$work/adapted/means" "$work/adapted/variances" "$out/"
"$bin_dir/rackscan-mixw-to-sendump" "$work/adapted/mixture_weights" "$out/sendump" 2> "$work/sendump.log" ||
  { cat "$work/sendump.log" >&2; exit 1; }
frames=$(awk '/^overall>/ {print $3}' "$work/bw.log")
{
  echo "MAP adaptation of $model (means, variances and mixture weights; transitions unchanged)"
  if [[ "$data" == "$work/data" ]]; then echo "recordings: the adapt split of make_testset.sh"; else echo "recordings: $data"; fi
  echo "$index utterances, $frames frames of 10 ms"
  echo "made by services/speech_intent/adapt/train_map.sh"
} > "$out/adaptation.txt"
echo "train_map.sh: adapted means, variances and mixture weights from $index recordings ($frames frames) in $out" >&2
