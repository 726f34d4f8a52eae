"""The paper's analysis: flight metrics, fronts, spring (Eq. 34), Results 1-3, offline flights."""
