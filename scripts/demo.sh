#!/usr/bin/env bash
# The main job on the embedded default. There are no real weights on a fresh machine, so the
# default model is SYNTHETIC: an OpenVLA-shaped LLaMA checkpoint (bf16, two shards, padded
# vocabulary) with random weights and motion neurons planted at known places. The job writes it
# to demo/model, inspects it, projects every neuron into vocabulary space, matches the motion
# concept and filters the candidates into a neuron set; with a real checkpoint, run the same
# commands on its folder.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup.sh
cmake -S . -B build -G Ninja -DCMAKE_BUILD_TYPE=Release >/dev/null
cmake --build build

interp=build/interp
model=demo/model
# Six motion neurons in the second half of the network (where the paper finds them), two of
# them polysemantic (motion mixed with other words), for the curation step to catch.
plants="up@9:117,down@10:802,left@11:33,right@12:610,forward@13:1001,backward@14:256"
plants+=",up+open@12:77,down+fast@15:500"

echo "== interp synth: writing a SYNTHETIC checkpoint with planted motion neurons to $model"
$interp synth "$model" --layout openvla --dtype bf16 --shards 2 --layers 16 --d-model 256 --d-ff 1024 \
  --heads 8 --vocab 4096 --seed 1 --plant "$plants" --force
echo
echo "== interp inspect $model"
$interp inspect "$model"
echo
echo "== interp project: top-20 tokens of every FFN neuron -> demo/projection.safetensors"
$interp project "$model" --out demo/projection.safetensors
echo
echo "== interp match --concept motion: the 5 nearest neurons to each motion word -> demo/candidates.json"
$interp match --cache demo/projection.safetensors --model "$model" --concept motion --out demo/candidates.json
echo
echo "== interp filter --auto: drop polysemantic candidates, keep the strongest 10 -> demo/motion-set.json"
$interp filter demo/candidates.json --auto --keep 10 --out demo/motion-set.json
echo
echo "== interp report: an HTML page with figures -> demo/report/index.html"
$interp report --model "$model" --cache demo/projection.safetensors --set demo/motion-set.json --out demo/report
echo
echo "== interp forward: the model on a prompt, first as it is, then with the set's activations replaced"
$interp forward "$model" --text "move the arm" --generate 4
$interp forward "$model" --text "move the arm" --set demo/motion-set.json --mode replace --alpha 0.01 --generate 4
echo
echo "== interp ui --headless: the curation workbench rendered offscreen -> demo/ui.png"
rm -f demo/ui-session.json  # a fresh session each run: the demo model is rewritten above
$interp ui --model "$model" --cache demo/projection.safetensors --candidates demo/candidates.json \
  --session demo/ui-session.json --out demo/ui-set.json --headless --screenshot demo/ui.png
echo
echo "== interp sim: where steering is validated — the scripted expert on a MuJoCo task -> demo/sim/"
$interp sim --suite goal --task red_cube_in_bowl --seed 7 --expert --frames demo/sim --frame-every 10
echo
echo "Open demo/report/index.html in a browser to read the neurons found; run the same interp ui"
echo "command without --headless --screenshot to curate the candidates in a window;"
echo "demo/sim/contact_sheet.png shows the robot's episode."
