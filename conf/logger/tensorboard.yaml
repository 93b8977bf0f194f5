# TensorBoard events in <run_dir>/tb: tensorboard --logdir outputs
tensorboard:
  _target_: sacrl.loggers.TensorboardLogger
