# One Bubble render split over a Kubernetes Indexed Job: pod i of `completions` renders
# its share of the frames (deploy/frame_range.sh) into a shared volume. The parts are
# byte-identical to one whole run, and `--resume` lets a retried pod skip finished frames.
#
#   docker build -f deploy/Dockerfile -t REGISTRY/bubble:latest . && docker push REGISTRY/bubble:latest
#   kubectl apply -f deploy/k8s/render-job.yaml        # after editing image, FRAMES, the volume
#   kubectl wait --for=condition=complete job/bubble-render --timeout=4h
#
# Set `completions` and `parallelism` together with PARTS (the number of parts).
apiVersion: batch/v1
kind: Job
metadata:
  name: bubble-render
spec:
  completionMode: Indexed
  completions: 8
  parallelism: 8
  backoffLimitPerIndex: 2
  template:
    spec:
      restartPolicy: Never
      containers:
        - name: render
          image: REGISTRY/bubble:latest
          env:
            - name: SCENE
              value: assets/scenes/foam.toml
            - name: FRAMES
              value: "96"
            - name: PARTS
              value: "8"
            - name: RENDER_OPTIONS
              value: "--spp 256"
          command: ["/bin/sh", "-c"]
          args:
            - |
              set -eu
              range=$(sh deploy/frame_range.sh "$JOB_COMPLETION_INDEX" "$PARTS" "$FRAMES")
              if [ -z "$range" ]; then echo "no frames for pod $JOB_COMPLETION_INDEX"; exit 0; fi
              echo "pod $JOB_COMPLETION_INDEX of $PARTS: frames $range of $FRAMES"
              exec bubble render "$SCENE" --out /out --frame-range "$range" --resume $RENDER_OPTIONS
          resources:
            requests:
              cpu: "8"
              memory: 8Gi
            limits:
              memory: 8Gi
          volumeMounts:
            - name: out
              mountPath: /out
      volumes:
        - name: out
          persistentVolumeClaim:
            claimName: bubble-frames
