# conf/ is shipped as the package torchbuffet.conf so that Hydra finds it after any install.
