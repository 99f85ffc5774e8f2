# rackscan-vehicle-detection: gRPC 50052, metrics 9152. Config: the image's /etc/rackscan/ copy of deploy/config/vehicle_detection.pbtxt.
apiVersion: apps/v1
kind: Deployment
metadata:
  name: vehicle-detection
  labels: { app.kubernetes.io/name: vehicle-detection }
spec:
  replicas: 1
  selector:
    matchLabels: { app.kubernetes.io/name: vehicle-detection }
  template:
    metadata:
      labels: { app.kubernetes.io/name: vehicle-detection }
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
        - name: vehicle-detection
          image: rackscan-vehicle-detection:latest
          imagePullPolicy: IfNotPresent
          command: ["rackscan-vehicle-detection"]
          args: ["--config", "/etc/rackscan/vehicle_detection.pbtxt", "--listen", "0.0.0.0:50052", "--metrics", "0.0.0.0:9152"]
          ports:
            - { name: grpc, containerPort: 50052, protocol: TCP }
            - { name: metrics, containerPort: 9152, protocol: TCP }
          startupProbe:
            grpc: { port: 50052 }
            periodSeconds: 2
            failureThreshold: 30
          readinessProbe:
            grpc: { port: 50052 }
            periodSeconds: 5
          livenessProbe:
            grpc: { port: 50052 }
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
  name: vehicle-detection
  labels: { app.kubernetes.io/name: vehicle-detection }
spec:
  selector: { app.kubernetes.io/name: vehicle-detection }
  ports:
    - { name: grpc, port: 50052, targetPort: grpc, protocol: TCP, appProtocol: grpc }
    - { name: metrics, port: 9152, targetPort: metrics, protocol: TCP, appProtocol: http }
