"""Suite-wide setup: one torch thread, as ``python -m ecode.train`` uses (``torch_threads: 1``).

Small MLPs gain little from more threads (``benchmarks/results/torch_threads.md``); with two on a busy
2-core machine a PPO trial ran 36-47x slower (``benchmarks/results/torch_threads_busy.md``), and the
suite took 21 min instead of 8, so in-process tests run as the CLI does.
"""

import torch

torch.set_num_threads(1)
