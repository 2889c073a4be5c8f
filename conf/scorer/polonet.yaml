# POLoNet: the trained U-Net's two outputs replace the exact POLo sums;
# score = (explore + beta * exploit) * exp(-lambda d_z). One network serves every beta.
_target_: polo.learning.scorer.PoloNetScorer
checkpoint: ${protocol.polonet_checkpoint}   # polonet-v1 file (a bare name: of polo/assets/polonet);
                      # null = polo/assets/polonet/polonet.pt. The protocol names the one labelled under it
device: cpu           # torch device (cpu | cuda | cuda:1 | mps)
num_threads: 1        # torch intra-op threads (process-wide; null = torch default). 1: parallel
                      # eval jobs and a busy machine make OpenMP threads spin against each other
elevation_deg: null   # null = its labels' ray set (in the checkpoint); a list must be that one
precision: fp32       # fp32: the same decisions on every CPU | bf16 (opt-in: ~3x faster where the CPU
                      # runs bf16 natively, other decisions) | auto (bf16 where native, else fp32)
