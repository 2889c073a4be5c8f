# POLoNet U-Net: 15 height layers in, exploration + exploitation sums out.
# Sized for CPU: ~0.7M parameters, a decision in tens of ms on 2 cores (benchmarks/polonet.py).
_target_: polo.learning.unet.PoloUNet
in_channels: 15          # height layers of the 10 cm scoring grid (0-1.5 m)
out_channels: 2          # exploration, exploitation
base_channels: 12        # width of the first level; doubles per level (CPU-sized)
depth: 4                 # 2x down-samplings (192 -> 12): bottleneck sees the whole crop
max_channels: 96         # cap on deeper levels' width
skip_connections: true   # false = the paper's "w/o skip connections" ablation
