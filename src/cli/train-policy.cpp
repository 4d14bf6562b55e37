// interp train-policy: being written (issue #13).
