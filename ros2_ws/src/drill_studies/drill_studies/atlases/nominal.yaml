name: nominal
description: "The paper's operating point (Fig. 9 timeline, Liu string, Table-1 values) for every controller."
base: fig9_smc3
controllers: [smc1, smc2, smc3, baseline, stiff_pi, soft_torque, z_torque]
