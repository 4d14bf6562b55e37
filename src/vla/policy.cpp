// src/vla/policy.cpp: being written (issue #13).
