# rackscan-speech-intent: gRPC 50055, metrics 9155. Config: the image's /etc/rackscan/ copy of deploy/config/speech_intent.pbtxt.
apiVersion: apps/v1
kind: Deployment
metadata:
  name: speech-intent
  labels: { app.kubernetes.io/name: speech-intent }
spec:
  replicas: 1
  selector:
    matchLabels: { app.kubernetes.io/name: speech-intent }
  template:
    metadata:
      labels: { app.kubernetes.io/name: speech-intent }
    spec:
      automountServiceAccountToken: false
      securityContext:
        runAsNonRoot: true
        runAsUser: 10001
        runAsGroup: 10001
        fsGroup: 10001
        seccompProfile: { type: RuntimeDefault }
      terminationGracePeriodSeconds: 15
      containers:
        - name: speech-intent
          image: rackscan-speech-intent:latest
          imagePullPolicy: IfNotPresent
          command: ["rackscan-speech-intent"]
          args: ["--config", "/etc/rackscan/speech_intent.pbtxt", "--listen", "0.0.0.0:50055", "--metrics", "0.0.0.0:9155"]
          ports:
            - { name: grpc, containerPort: 50055, protocol: TCP }
            - { name: metrics, containerPort: 9155, protocol: TCP }
          startupProbe:
            grpc: { port: 50055 }
            periodSeconds: 2
            failureThreshold: 30
          readinessProbe:
            grpc: { port: 50055 }
            periodSeconds: 5
          livenessProbe:
            grpc: { port: 50055 }
            periodSeconds: 10
            failureThreshold: 3
          resources:
            requests: { cpu: 250m, memory: 256Mi }
            limits: { cpu: 1, memory: 1Gi }
          securityContext:
            allowPrivilegeEscalation: false
            readOnlyRootFilesystem: true
            capabilities: { drop: [ALL] }
          volumeMounts:
            - { name: tmp, mountPath: /tmp }
      volumes:
        - name: tmp
          emptyDir: { medium: Memory, sizeLimit: 64Mi }
---
apiVersion: v1
kind: Service
metadata:
  name: speech-intent
  labels: { app.kubernetes.io/name: speech-intent }
spec:
  selector: { app.kubernetes.io/name: speech-intent }
  ports:
    - { name: grpc, port: 50055, targetPort: grpc, protocol: TCP, appProtocol: grpc }
    - { name: metrics, port: 9155, targetPort: metrics, protocol: TCP, appProtocol: http }
