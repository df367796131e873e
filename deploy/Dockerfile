# A container that runs `bubble render` headless (the CPU path tracer, or lavapipe when
# the GPU backend is asked for without a GPU), for deploy/k8s/render-job.yaml.
#   docker build -f deploy/Dockerfile -t bubble:latest .
FROM rust:1-bookworm AS build
WORKDIR /src
COPY . .
RUN cargo build --release -p bubble-app

FROM debian:bookworm-slim
RUN apt-get update && apt-get install -y --no-install-recommends \
      mesa-vulkan-drivers libvulkan1 ca-certificates \
    && rm -rf /var/lib/apt/lists/*
WORKDIR /opt/bubble
COPY --from=build /src/target/release/bubble /usr/local/bin/bubble
COPY assets assets
COPY deploy deploy
ENV XDG_RUNTIME_DIR=/tmp/xdg BUBBLE_ASSETS=/opt/bubble/assets
RUN mkdir -m 700 /tmp/xdg
ENTRYPOINT []
CMD ["bubble", "--help"]
