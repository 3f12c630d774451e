// Element-wise activations of the network engine, forward and backward (host/nn/activation.cpp,
// which holds the C++ reference). `kind` is Activation's value: 0 ReLU, 1 LeakyReLU (slope),
// 2 tanh, 3 sigmoid. The derivatives are taken from x, not from the forward's output: 1 - y^2
// and y (1 - y) lose most of their digits where y nears 1 (tanh at x = 4: 1e-4 relative error).

inline float activate(float x, int kind, float slope) {
  switch (kind) {
    case 0:
      return fmax(x, 0.0f);
    case 1:
      return x > 0.0f ? x : slope * x;
    case 2:
      return tanh(x);
    default:
      return 1.0f / (1.0f + exp(-x));
  }
}

inline float derivative(float x, int kind, float slope) {
  switch (kind) {
    case 0:
      return x > 0.0f ? 1.0f : 0.0f;
    case 1:
      return x > 0.0f ? 1.0f : slope;
    case 2: {
      const float c = cosh(x);  // 1 - tanh^2 = 1 / cosh^2; cosh's overflow gives the limit 0
      return 1.0f / (c * c);
    }
    default: {
      const float e = exp(-fabs(x));  // s (1 - s) = e / (1 + e)^2, symmetric in x
      return e / ((1.0f + e) * (1.0f + e));
    }
  }
}

kernel void nn_activation_forward(global const float* x, int n, int kind, float slope, global float* y) {
  const int i = get_global_id(0);
  if (i < n) y[i] = activate(x[i], kind, slope);
}

kernel void nn_activation_backward(global const float* x, global const float* dy, int n, int kind, float slope,
                                   global float* dx) {
  const int i = get_global_id(0);
  if (i < n) dx[i] = dy[i] * derivative(x[i], kind, slope);
}
