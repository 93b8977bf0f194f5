# TensorBoard events in <run_dir>/tb: tensorboard --logdir outputs
tensorboard: {}
