// src/vla/train.cpp: being written (issue #13).
