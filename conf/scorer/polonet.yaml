# POLoNet: the trained U-Net's two outputs replace the exact POLo sums;
# score = (explore + beta * exploit) * exp(-lambda d_z). One network serves every beta.
_target_: polo.learning.scorer.PoloNetScorer
checkpoint: null      # polonet-v1 file; null = the shipped polo/assets/polonet/polonet.pt
device: cpu           # torch device (cpu | cuda | cuda:1 | mps)
num_threads: 1        # torch intra-op threads (process-wide; null = torch default). 1: parallel
                      # eval jobs and a busy machine make OpenMP threads spin against each other
precision: auto       # auto = bf16 autocast where the CPU/GPU runs bf16 natively (AVX-512 BF16 /
                      # AMX), else fp32 | bf16 | fp32
