// src/vla/demos.cpp: being written (issue #13).
