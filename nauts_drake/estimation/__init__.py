"""State estimation: the EKF LeafSystem (`ekf`), consistency measures (`consistency`) and the
estimation test lap (`course`). See docs/estimation.md."""
