# Makes meanabs_distance.onnx, the test fixture for `tuv eval --lpips`: a model with LPIPS's
# interface (inputs in0, in1: N x 3 x H x W in [-1, 1]; output N x 1 x 1 x 1) that computes the
# mean absolute difference, so the plumbing can be tested with a known answer. It is not LPIPS.
# (A 1x1 convolution and a global average pool: OpenCV 4.6's ONNX importer returns NaN for
# ReduceMean.)   /usr/bin/python3 tests/data/make_meanabs_onnx.py   (needs python3-torch)
import torch


class MeanAbs(torch.nn.Module):
    def __init__(self):
        super().__init__()
        self.mix = torch.nn.Conv2d(3, 1, 1, bias=False)
        with torch.no_grad():
            self.mix.weight.fill_(1.0 / 3)

    def forward(self, a, b):
        return torch.nn.functional.adaptive_avg_pool2d(self.mix((a - b).abs()), 1)


x = torch.zeros(1, 3, 16, 16)
torch.onnx.export(MeanAbs(), (x, x), "meanabs_distance.onnx", input_names=["in0", "in1"], output_names=["d"],
                  dynamic_axes={"in0": {2: "h", 3: "w"}, "in1": {2: "h", 3: "w"}}, opset_version=11)
