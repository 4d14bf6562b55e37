#!/usr/bin/env bash
# The main job on the embedded default model, models/minivla: a small LLaMA-architecture VLA
# trained here (interp train-policy) that acts in the MuJoCo suites by saying its motions in
# words. The job inspects it, projects every FFN neuron into vocabulary space, matches the motion
# concept, records each candidate's activations while the policy acts (evidence) and reports the
# candidates with them, attributes one step's word to the neurons that wrote it, filters the
# candidates into a neuron set, runs the policy on a suite without and with the set's
# activations replaced, evaluates the set by steering height open loop and closed loop (PID),
# runs the PID evaluation again to show it reproduces, writes a report with the steering
# section, and renders the workbench with a step of the policy opened in its step view. With
# a real checkpoint (OpenVLA-7B), run the same discovery commands on its folder.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup.sh
cmake -S . -B build -G Ninja -DCMAKE_BUILD_TYPE=Release >/dev/null
cmake --build build

interp=build/interp
model=models/minivla
out=demo
mkdir -p "$out"

echo "== interp inspect $model"
$interp inspect "$model"
echo
echo "== interp project --final-norm: top-20 tokens of every FFN neuron -> $out/projection.safetensors"
# minivla keeps its output scale in model.norm: read raw, its value vectors project to nearly
# uniform distributions (project says so); through model.norm, as the model reads its last
# layer, they are peaked (model card, "Its neurons").
$interp project "$model" --final-norm --out "$out/projection.safetensors"
echo
echo "== interp match --concept motion: the 5 nearest neurons to each motion word -> $out/candidates.json"
$interp match --cache "$out/projection.safetensors" --model "$model" --concept motion --out "$out/candidates.json"
echo
echo "== interp evidence: each candidate's activation at every step of the goal suite's seeds 0-2 -> $out/evidence.json"
$interp evidence --policy "$model" --candidates "$out/candidates.json" --suite goal --seeds 0-2 --threads 2 -q \
  --out "$out/evidence.json"
echo
echo "== interp report --candidates --evidence: every candidate's top tokens and its activations -> $out/candidates-report/index.html"
$interp report --model "$model" --cache "$out/projection.safetensors" --candidates "$out/candidates.json" \
  --evidence "$out/evidence.json" --out "$out/candidates-report"
echo
echo "== interp attribute: which neurons made the policy say its z word at one step of open_drawer"
$interp attribute --policy "$model" --suite goal --task open_drawer --seed 0 --step 40 --slot z --top 5 --ablate 5
echo
echo "== interp filter --auto: drop polysemantic candidates, keep the strongest 10 -> $out/motion-set.json"
$interp filter "$out/candidates.json" --auto --keep 10 --out "$out/motion-set.json"
echo
echo "== interp sim: the policy on the goal suite's seeds 0-2, as it is"
$interp sim --suite goal --policy "$model" --seeds 0-2 --threads 2
echo
echo "== interp sim: the same seeds with the motion set's activations replaced by 10"
$interp sim --suite goal --policy "$model" --seeds 0-2 --threads 2 --set "$out/motion-set.json" --mode replace --alpha 10
echo
echo "== interp eval: steering height with the set, open loop (static alpha 20) and closed loop (PID), seeds 0-2"
for c in static:20 pid; do
  $interp eval --policy "$model" --set "$out/motion-set.json" --concept height --controller $c --suite goal --seeds 0-2 \
    --threads 2 -q --out "$out/eval-${c/:/}.json"
done
echo
echo "== interp reproduce: the PID evaluation's episodes run again, compared value for value with the file"
$interp reproduce "$out/eval-pid.json" -q --threads 2
echo
echo "== interp report: an HTML page with figures and the steering section -> $out/report/index.html"
$interp report --model "$model" --cache "$out/projection.safetensors" --set "$out/motion-set.json" \
  --eval "$out/eval-static20.json" --eval "$out/eval-pid.json" --out "$out/report"
echo
echo "== interp ui --headless: the curation workbench rendered offscreen -> $out/ui.png"
rm -f "$out/ui-session.json"
ui=(ui --model "$model" --cache "$out/projection.safetensors" --candidates "$out/candidates.json" --session "$out/ui-session.json"
  --out "$out/ui-set.json" --evidence "$out/evidence.json" --policy "$model" --suite goal)
$interp "${ui[@]}" --headless --screenshot "$out/ui.png"
echo
echo "== interp ui --headless: the first candidate's top step opened in the step view and the candidate set to 10 -> $out/ui-step.png"
cat >"$out/ui-step-script.json" <<'EOF'
[{"key": "Home"}, {"wait": 2}, {"click": "Evidence"}, {"wait": 2}, {"click": "open top step 1"}, {"wait": 2},
 {"click": "Set selected"}, {"wait": 2}]
EOF
$interp "${ui[@]}" --headless --script "$out/ui-step-script.json" --screenshot "$out/ui-step.png"
echo
echo "== interp sim --frames: one episode of the policy -> $out/sim/contact_sheet.png"
$interp sim --suite goal --task red_cube_in_bowl --seed 7 --policy "$model" --frames "$out/sim" --frame-every 10
echo
echo "Open $out/candidates-report/index.html in a browser to read the neurons found and"
echo "$out/report/index.html for the set and its steering; run the same interp ui"
echo "command without --headless --screenshot to curate the candidates in a window, with"
echo "each one's evidence and a step view of the policy ($out/ui-step.png);"
echo "$out/sim/contact_sheet.png shows the policy's episode."
