"""The model as a Functional Mock-up Unit (FMI 2.0 Model Exchange); see `export.export_fmu`."""

from vehicle_eom.runtime.fmu.export import FMUError, FMUInfo, build_binary, export_fmu, platform_folder

__all__ = ["FMUError", "FMUInfo", "build_binary", "export_fmu", "platform_folder"]
