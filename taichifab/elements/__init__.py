"""Element formulations. ``quad_reference`` is numpy only; the kernels import Taichi."""
