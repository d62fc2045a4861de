# Filled in by the GPU runtime work.
